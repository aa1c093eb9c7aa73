//! `reynolds cache ls | verify | explain KEY | gc STUDY...`: look into and tidy the result cache
//! (reynolds-cache). `gc` keeps what the given studies' task graphs reach.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use reynolds_cache::{Listing, Store};

use super::session::{cache_dir, existing_store, prepare};
use super::CliError;

/// Arguments of `reynolds cache`.
#[derive(Debug, Args)]
pub struct CacheArgs {
    /// Cache directory [default: $REYNOLDS_CACHE, else ./.reynolds-cache].
    #[arg(long, global = true, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// What to do with the cache.
    #[command(subcommand)]
    pub command: CacheCommand,
}

/// Subcommands of `reynolds cache`.
#[derive(Debug, Subcommand)]
pub enum CacheCommand {
    /// List entries: key, kind, size, age and parameters.
    Ls,
    /// Re-hash every file of every entry; exit 1 on any mismatch. Bad entries are moved to
    /// quarantine-v1/ so they are recomputed, never used.
    Verify {
        /// Only report; leave bad entries where they are.
        #[arg(long)]
        no_quarantine: bool,
    },
    /// Print the canonical task description behind a key (or a unique prefix of 4+ characters).
    Explain {
        /// The key or key prefix (as `cache ls` shows it).
        key: String,
    },
    /// Remove every entry that none of the given studies needs (and leftovers of crashed
    /// writers). Entries being written are left alone.
    Gc {
        /// Study files whose tasks are kept (at least one: the rest of the cache goes).
        #[arg(required = true)]
        studies: Vec<PathBuf>,
        /// Only report what would be removed.
        #[arg(long)]
        dry_run: bool,
    },
}

/// Do what the subcommand says.
pub fn run(args: &CacheArgs) -> Result<(), CliError> {
    // Looking must not create a cache where there is none.
    let Some(store) = existing_store(args.cache.as_deref())? else {
        let dir = cache_dir(args.cache.as_deref());
        return match &args.command {
            CacheCommand::Explain { key } => Err(CliError::Input(format!(
                "no cache at {} (so no entry {key}); give --cache DIR or set REYNOLDS_CACHE",
                dir.display()
            ))),
            _ => {
                println!("no cache at {}", dir.display());
                Ok(())
            }
        };
    };
    match &args.command {
        CacheCommand::Ls => ls(&store),
        CacheCommand::Verify { no_quarantine } => verify(&store, !no_quarantine),
        CacheCommand::Explain { key } => {
            print!("{}", store.explain(key)?);
            Ok(())
        }
        CacheCommand::Gc { studies, dry_run } => gc(&store, studies, *dry_run),
    }
}

fn ls(store: &Store) -> Result<(), CliError> {
    let Listing {
        mut entries,
        broken,
        stale,
    } = store.ls()?;
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    entries.sort_by(|a, b| (&a.kind, b.created_unix).cmp(&(&b.kind, a.created_unix)));
    println!(
        "{:<16}  {:<20}  {:>9}  {:>5}  PARAMETERS",
        "KEY", "KIND", "SIZE", "AGE"
    );
    let mut total = 0;
    for e in &entries {
        total += e.size;
        let key = e.key.to_hex();
        let age = human_age(e.age(now).as_secs());
        let params = e.params.to_compact();
        println!(
            "{:<16}  {:<20}  {:>9}  {age:>5}  {params}",
            &key[..16],
            e.kind,
            human_size(e.size)
        );
    }
    println!("{} entries, {}", entries.len(), human_size(total));
    for old in &stale {
        println!(
            "{}: {} entries ({}) of an older version of reynolds, stale (their keys are no \
             longer computed); `reynolds cache gc STUDY...` removes them",
            old.name,
            old.entries,
            human_size(old.bytes)
        );
    }
    if !broken.is_empty() {
        eprintln!(
            "warning: {} item(s) in the cache are not valid entries; run `reynolds cache verify`",
            broken.len()
        );
    }
    Ok(())
}

fn verify(store: &Store, quarantine: bool) -> Result<(), CliError> {
    let report = store.verify(quarantine)?;
    for p in &report.problems {
        match &p.quarantined {
            Some(to) => println!(
                "BAD {}: {} (moved to {})",
                p.path.display(),
                p.reason,
                to.display()
            ),
            None => println!("BAD {}: {}", p.path.display(), p.reason),
        }
    }
    println!(
        "{} entries verified ({}), {} bad",
        report.ok,
        human_size(report.bytes),
        report.problems.len()
    );
    if report.stale_staging > 0 {
        println!(
            "{} unfinished write(s) of dead processes (harmless; gc removes them)",
            report.stale_staging
        );
    }
    if report.is_clean() {
        return Ok(());
    }
    let what = if quarantine {
        "moved to quarantine and will be recomputed"
    } else {
        "left in place"
    };
    let n = report.problems.len();
    let (entries, verb) = if n == 1 {
        ("entry", "does not match its manifest")
    } else {
        ("entries", "do not match their manifests")
    };
    Err(CliError::Failed(format!(
        "cache verify: {n} {entries} {verb} ({what})"
    )))
}

fn gc(store: &Store, studies: &[PathBuf], dry_run: bool) -> Result<(), CliError> {
    let mut keep = std::collections::HashSet::new();
    // Every study is loaded before anything is removed: a typo in one must not cost the others.
    for study in studies {
        let prepared = prepare(study, &[], Some(store))?;
        keep.extend(prepared.graph.dag.node_weights().map(|n| n.key));
        keep.extend(prepared.graph.engine_keys());
        // Every calibration trial's Reynolds entry: the replay of the trials reads them.
        let trials = prepared.calibrated.iter().flat_map(|c| &c.trials);
        keep.extend(trials.map(|t| t.reynolds));
    }
    let report = store.gc(&keep, dry_run)?;
    let verb = if dry_run { "would remove" } else { "removed" };
    for old in &report.stale {
        println!(
            "{verb} {} (stale: {} entries, {})",
            old.name,
            old.entries,
            human_size(old.bytes)
        );
    }
    println!(
        "{verb} {} entries ({}), {} leftovers; kept the {} tasks of {} studies; {} busy",
        report.removed.len(),
        human_size(report.freed_bytes),
        report.debris.len(),
        keep.len(),
        studies.len(),
        report.busy.len()
    );
    Ok(())
}

fn human_size(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut x = bytes as f64;
    let mut unit = 0;
    while x >= 1024.0 && unit + 1 < UNITS.len() {
        x /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} B")
    } else {
        format!("{x:.1} {}", UNITS[unit])
    }
}

fn human_age(secs: u64) -> String {
    match secs {
        s if s < 60 => format!("{s}s"),
        s if s < 3600 => format!("{}m", s / 60),
        s if s < 86_400 => format!("{}h", s / 3600),
        s => format!("{}d", s / 86_400),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_ages_read_well() {
        assert_eq!(human_size(999), "999 B");
        assert_eq!(human_size(1536), "1.5 KiB");
        assert_eq!(human_age(59), "59s");
        assert_eq!(human_age(7200), "2h");
    }
}

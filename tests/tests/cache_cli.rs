//! `reynolds cache ls | verify | explain` run as a real binary on a cache made with the library
//! (issue 4, item 5; CLI contract: `--cache DIR` or `REYNOLDS_CACHE`, verify exits 1 on mismatch).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use reynolds_cache::{Lookup, Store, Task};

mod common;

/// A scratch folder removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Scratch {
        let p = std::env::temp_dir().join(format!("reynolds-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        Scratch(p)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn reynolds(args: &[&str], env_cache: Option<&Path>) -> Output {
    let mut cmd = Command::new(common::reynolds_bin());
    cmd.args(args).env_remove("REYNOLDS_CACHE");
    if let Some(dir) = env_cache {
        cmd.env("REYNOLDS_CACHE", dir);
    }
    cmd.output()
        .unwrap_or_else(|e| panic!("cannot run reynolds: {e}"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn put(store: &Store, task: &Task) -> reynolds_cache::Entry {
    match store.get_or_lock(task) {
        Ok(Lookup::Miss(w)) => {
            w.write("data.bin", b"some result")
                .unwrap_or_else(|e| panic!("{e}"));
            w.commit().unwrap_or_else(|e| panic!("{e}"))
        }
        other => panic!("expected a miss, got {other:?}"),
    }
}

#[test]
fn cache_ls_verify_explain() {
    let scratch = Scratch::new("cache-cli");
    let dir = scratch.0.join("cache");
    let store = Store::open(&dir).unwrap_or_else(|e| panic!("{e}"));
    let task =
        |mach: f64| Task::new("simulate", "1", &[("mach", mach)]).unwrap_or_else(|e| panic!("{e}"));
    let a = put(&store, &task(0.3));
    put(&store, &task(1.0));
    let d = dir.to_str().unwrap_or_default();

    let ls = reynolds(&["cache", "ls", "--cache", d], None);
    assert_eq!(ls.status.code(), Some(0), "{}", text(&ls.stderr));
    let out = text(&ls.stdout);
    assert!(
        out.contains(&a.key().to_hex()[..16]) && out.contains("simulate"),
        "{out}"
    );
    assert!(out.contains("2 entries"), "{out}");
    let via_env = reynolds(&["cache", "ls"], Some(&dir));
    assert_eq!(
        text(&via_env.stdout),
        out,
        "REYNOLDS_CACHE names the same cache"
    );

    let ex = reynolds(
        &["cache", "--cache", d, "explain", &a.key().to_hex()[..12]],
        None,
    );
    assert_eq!(ex.status.code(), Some(0), "{}", text(&ex.stderr));
    assert!(
        text(&ex.stdout).contains(&task(0.3).canonical_json()),
        "{}",
        text(&ex.stdout)
    );
    assert_eq!(
        reynolds(&["cache", "--cache", d, "explain", "zz"], None)
            .status
            .code(),
        Some(2)
    );

    assert_eq!(
        reynolds(&["cache", "verify", "--cache", d], None)
            .status
            .code(),
        Some(0)
    );
    let data = a.dir().join("data.bin");
    let mut bytes = std::fs::read(&data).unwrap_or_default();
    bytes[3] ^= 0x01;
    std::fs::write(&data, bytes).unwrap_or_else(|e| panic!("{e}"));
    let bad = reynolds(&["cache", "verify", "--cache", d], None);
    assert_eq!(
        bad.status.code(),
        Some(1),
        "a flipped byte must fail verify"
    );
    let err = text(&bad.stderr);
    assert!(
        err.starts_with("error: cache verify: 1 entry does not match its manifest"),
        "{err}"
    );
    // It was quarantined: the cache is valid again and the entry is gone (to be recomputed).
    assert_eq!(
        reynolds(&["cache", "verify", "--cache", d], None)
            .status
            .code(),
        Some(0)
    );
    assert!(text(&reynolds(&["cache", "ls", "--cache", d], None).stdout).contains("1 entries"));
}

#[test]
fn looking_at_a_missing_cache_creates_nothing() {
    let scratch = Scratch::new("cache-cli-none");
    let dir = scratch.0.join("nothing-here");
    let out = reynolds(
        &["cache", "ls", "--cache", dir.to_str().unwrap_or_default()],
        None,
    );
    assert_eq!(out.status.code(), Some(0));
    assert!(text(&out.stdout).starts_with("no cache at"));
    assert!(!dir.exists());
}

/// Entries of an older layout (here objects-v1, keys of an older key scheme) are listed as
/// stale and removed by gc; the current entries stay.
#[test]
fn stale_layouts_are_listed_and_collected() {
    let scratch = Scratch::new("cache-cli-stale");
    let dir = scratch.0.join("cache");
    let store = Store::open(&dir).unwrap_or_else(|e| panic!("{e}"));
    put(
        &store,
        &Task::new("simulate", "1", &[("mach", 0.3)]).unwrap_or_else(|e| panic!("{e}")),
    );
    let old = dir.join("objects-v1").join("ab").join("ab".repeat(32));
    std::fs::create_dir_all(&old).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(old.join("data.bin"), [7u8; 1000]).unwrap_or_else(|e| panic!("{e}"));
    let d = dir.to_str().unwrap_or_default();
    let ls = text(&reynolds(&["cache", "ls", "--cache", d], None).stdout);
    assert!(ls.contains("1 entries"), "the current entry: {ls}");
    assert!(
        ls.contains("objects-v1: 1 entries (1000 B)") && ls.contains("stale"),
        "{ls}"
    );
    let study = scratch.0.join("s.yaml");
    std::fs::write(
        &study,
        "name: s\nanalysis:\n  spectra: { from: 0.1, to: 0.1, every: 0.1 }\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let s = study.to_str().unwrap_or_default();
    let dry = reynolds(&["cache", "gc", s, "--dry-run", "--cache", d], None);
    assert!(
        text(&dry.stdout).contains("would remove objects-v1"),
        "{}",
        text(&dry.stderr)
    );
    assert!(old.is_dir(), "a dry run removes nothing");
    let gc = reynolds(&["cache", "gc", s, "--cache", d], None);
    assert_eq!(gc.status.code(), Some(0), "{}", text(&gc.stderr));
    assert!(
        text(&gc.stdout).contains("removed objects-v1"),
        "{}",
        text(&gc.stdout)
    );
    assert!(!dir.join("objects-v1").exists());
    let ls = text(&reynolds(&["cache", "ls", "--cache", d], None).stdout);
    assert!(!ls.contains("stale"), "{ls}");
}

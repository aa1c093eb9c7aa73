//! Entries, corruption handling and the operations (issue 4, items 2, 4 and 5), in one process.

mod common;

use std::collections::HashSet;
use std::fs;
use std::sync::{Arc, Barrier};

use common::{children, ok, payload, put, task};
use reynolds_cache::{Canon, Error, Lookup, Store, TryLookup, MANIFEST, PARAMS};

fn store() -> (tempfile::TempDir, Store) {
    let dir = ok(tempfile::tempdir());
    let store = ok(Store::open(dir.path().join("cache"))).with_engine_version("engine 9.9");
    (dir, store)
}

#[test]
fn entry_layout_manifest_and_params_json() {
    let (_d, s) = store();
    let t = task(1);
    let Lookup::Miss(mut w) = ok(s.get_or_lock(&t)) else {
        panic!("hit in an empty cache")
    };
    ok(w.write("spectra/velocity.csv", b"k,E\n1,2\n"));
    {
        use std::io::Write;
        let mut f = ok(w.create("series.bin"));
        ok(f.write_all(&payload(&t, 5000)));
    }
    w.set_cpu_seconds(1.5);
    assert!(
        s.get(&t.key()).ok().flatten().is_none(),
        "visible before commit"
    );
    let e = ok(w.commit());

    let hex = t.key().to_hex();
    let dir = s.root().join("objects-v2").join(&hex[..2]).join(&hex);
    assert_eq!(e.dir(), dir);
    let m = e.manifest();
    let names: Vec<_> = m.files.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["params.json", "series.bin", "spectra/velocity.csv"]);
    assert_eq!(m.engine_version, "engine 9.9");
    assert_eq!(m.cpu_seconds, Some(1.5));
    assert!(m.wall_seconds >= 0.0 && !m.host.is_empty() && m.created_unix > 1_600_000_000);
    assert_eq!(m.task, t);

    // params.json is readable JSON of the parameters, for people and Python.
    let params = ok(fs::read_to_string(dir.join(PARAMS)));
    assert_eq!(ok(Canon::parse(&params)), *t.params());
    assert!(params.contains("\"mach\": 0.3"), "{params}");
    let manifest = ok(fs::read_to_string(dir.join(MANIFEST)));
    assert!(manifest.contains(&format!("\"key\": \"{hex}\"")));

    // A second lookup is a hit with the same contents.
    let again = ok(s.get(&t.key())).unwrap_or_else(|| panic!("committed entry not found"));
    assert_eq!(ok(again.read("series.bin")), payload(&t, 5000));
    assert!(children(&s.root().join("staging-v1")).is_empty());
}

#[test]
fn dropped_writer_leaves_nothing_and_frees_the_key() {
    let (_d, s) = store();
    let t = task(2);
    let Lookup::Miss(w) = ok(s.get_or_lock(&t)) else {
        panic!("hit")
    };
    ok(w.write("half", b"xx"));
    assert!(matches!(ok(s.try_get_or_lock(&t)), TryLookup::InProgress));
    drop(w);
    assert!(children(&s.root().join("staging-v1")).is_empty());
    assert!(matches!(ok(s.try_get_or_lock(&t)), TryLookup::Miss(_)));
}

#[test]
fn bad_file_names_are_refused() {
    let (_d, s) = store();
    let Lookup::Miss(w) = ok(s.get_or_lock(&task(3))) else {
        panic!("hit")
    };
    for bad in ["", "../x", "/abs", "a//b", "./a", MANIFEST, PARAMS, "a\\b"] {
        assert!(
            matches!(w.write(bad, b"x"), Err(Error::InvalidName { .. })),
            "{bad:?} accepted"
        );
    }
}

fn flip_byte(path: &std::path::Path, at: usize) {
    let mut bytes = ok(fs::read(path));
    bytes[at] ^= 0x01;
    ok(fs::write(path, bytes));
}

#[test]
fn flipped_byte_is_found_by_verify_then_recomputed() {
    let (_d, s) = store();
    let (good, bad) = (task(10), task(11));
    put(&s, &good);
    let e = put(&s, &bad);
    assert!(ok(s.verify(false)).is_clean());

    flip_byte(&ok(e.path("data.bin")), 500);
    // Reading through the entry checks the hash and refuses the bytes.
    assert!(matches!(e.read("data.bin"), Err(Error::Corrupt { .. })));
    let report = ok(s.verify(true));
    assert_eq!(report.ok, 1);
    assert_eq!(report.problems.len(), 1, "{report:?}");
    assert!(report.problems[0].reason.contains("data.bin"), "{report:?}");
    assert!(report.problems[0]
        .quarantined
        .as_ref()
        .is_some_and(|q| q.is_dir()));

    // Treated as missing: the next lookup computes it again; the good entry is untouched.
    assert!(ok(s.get(&bad.key())).is_none());
    let Lookup::Miss(w) = ok(s.get_or_lock(&bad)) else {
        panic!("corrupt entry served")
    };
    ok(w.write("data.bin", &payload(&bad, 1000)));
    ok(w.commit());
    assert!(ok(s.get(&good.key())).is_some());
    assert!(ok(s.verify(false)).is_clean());
    // gc empties the quarantine.
    let gc = ok(s.gc(&[good.key(), bad.key()].into(), false));
    assert!(gc.removed.is_empty() && gc.debris.len() == 1, "{gc:?}");
    assert!(children(&s.root().join("quarantine-v1")).is_empty());
}

#[test]
fn flipped_byte_in_manifest_or_params_is_never_served() {
    let (_d, s) = store();
    for (n, file, at) in [(20, MANIFEST, 40), (21, PARAMS, 5), (22, MANIFEST, 400)] {
        let t = task(n);
        let e = put(&s, &t);
        flip_byte(&e.dir().join(file), at);
        // Manifest damage is caught by the cheap lookup; params.json by verify (or verify_hits).
        let strict = s.clone().verify_hits(true);
        assert!(
            ok(strict.get(&t.key())).is_none(),
            "{file} byte {at} served"
        );
        let Lookup::Miss(w) = ok(s.get_or_lock(&t)) else {
            panic!("{file} byte {at} served")
        };
        ok(w.write("data.bin", &payload(&t, 1000)));
        ok(w.commit());
        assert!(ok(s.get(&t.key())).is_some());
    }
    assert!(
        ok(s.verify(false)).is_clean(),
        "recomputed entries replace the damaged ones"
    );
}

#[test]
fn missing_or_extra_files_are_problems() {
    let (_d, s) = store();
    let a = put(&s, &task(30));
    let b = put(&s, &task(31));
    ok(fs::remove_file(ok(a.path("data.bin"))));
    ok(fs::write(b.dir().join("stowaway"), b"?"));
    ok(fs::create_dir_all(s.root().join("objects-v2/zz")));
    let report = ok(s.verify(false));
    assert_eq!(report.problems.len(), 3, "{report:?}");
    let listing = ok(s.ls());
    assert_eq!(listing.entries.len(), 1, "only b lists as valid");
    assert_eq!(listing.broken.len(), 2);
}

#[test]
fn ls_lists_kind_size_age_and_parameters() {
    let (_d, s) = store();
    let e = put(&s, &task(40));
    put(&s, &task(41));
    let listing = ok(s.ls());
    assert_eq!(listing.entries.len(), 2);
    let info = listing.entries.iter().find(|i| i.key == e.key());
    let info = info.unwrap_or_else(|| panic!("entry not listed"));
    assert_eq!(info.kind, "test");
    assert_eq!(info.size, e.manifest().size());
    assert!(info.size > 1000);
    assert_eq!(info.params.get("n"), Some(&Canon::Int(40)));
    assert!(info.age(info.created_unix + 5).as_secs() == 5);
}

#[test]
fn keys_lists_committed_entries_only() {
    let (_d, s) = store();
    let a = put(&s, &task(50)).key();
    let b = put(&s, &task(51)).key();
    // Neither a writer in progress, a stray folder nor an empty cache's shards count.
    let Lookup::Miss(_pending) = ok(s.get_or_lock(&task(52))) else {
        panic!("hit for a new task")
    };
    ok(fs::create_dir_all(
        s.root().join("objects-v2").join("zz").join("junk"),
    ));
    assert_eq!(ok(s.keys()), HashSet::from([a, b]));
}

#[test]
fn explain_prints_the_canonical_description_and_resolves_prefixes() {
    let (_d, s) = store();
    let t = task(50).with_input("snapshot", task(49).key());
    let e = put(&s, &t);
    let hex = e.key().to_hex();
    let text = ok(s.explain(&hex[..10])).to_string();
    assert!(text.contains(&t.canonical_json()), "{text}");
    assert!(
        text.contains(&format!("snapshot = {}", task(49).key())),
        "{text}"
    );
    assert!(matches!(s.explain("abc"), Err(Error::InvalidKey(_))));
    assert!(matches!(
        s.explain(&"0".repeat(64)),
        Err(Error::NotFound(_))
    ));
}

#[test]
fn gc_keeps_reachable_entries_and_skips_busy_ones() {
    let (_d, s) = store();
    let input = put(&s, &task(60));
    let kept = put(&s, &task(61).with_input("in", input.key()));
    let junk = put(&s, &task(62));
    let busy = put(&s, &task(63));
    // An entry being replaced: it is damaged (a file is gone) and a writer holds its lock.
    ok(fs::remove_file(ok(busy.path("data.bin"))));
    let Lookup::Miss(w) = ok(s.get_or_lock(&task(63))) else {
        panic!("damaged entry served")
    };
    let keep: HashSet<_> = [kept.key()].into();

    let dry = ok(s.gc(&keep, true));
    assert_eq!(dry.removed, vec![junk.key()]);
    assert_eq!(dry.busy, vec![busy.key()]);
    assert!(
        ok(s.get(&junk.key())).is_some(),
        "dry run removed something"
    );

    ok(w.write("data.bin", b"new"));
    let lock_held_during_gc = w;
    let report = ok(s.gc(&keep, false));
    assert_eq!(report.removed, vec![junk.key()]);
    assert_eq!(report.busy, vec![busy.key()]);
    assert!(
        busy.dir().is_dir(),
        "gc removed an entry whose key is locked"
    );
    assert!(ok(s.get(&junk.key())).is_none());
    assert!(
        ok(s.get(&input.key())).is_some(),
        "inputs of kept entries are kept"
    );
    assert!(ok(s.get(&kept.key())).is_some());
    assert!(
        lock_held_during_gc.dir().is_dir(),
        "gc touched an entry being written"
    );
    ok(lock_held_during_gc.commit());
    assert!(ok(s.get(&task(63).key())).is_some());
    assert!(ok(s.verify(false)).is_clean());
}

#[test]
fn threads_racing_for_one_key_compute_it_once() {
    let (_d, s) = store();
    let t = task(70);
    let barrier = Arc::new(Barrier::new(4));
    let computed = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let handles: Vec<_> = (0..4)
        .map(|_| {
            let (s, t, b, c) = (s.clone(), t.clone(), barrier.clone(), computed.clone());
            std::thread::spawn(move || {
                b.wait();
                match ok(s.get_or_lock(&t)) {
                    Lookup::Hit(e) => ok(e.read("data.bin")),
                    Lookup::Miss(w) => {
                        c.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                        std::thread::sleep(std::time::Duration::from_millis(50));
                        ok(w.write("data.bin", &payload(&t, 1000)));
                        ok(ok(w.commit()).read("data.bin"))
                    }
                }
            })
        })
        .collect();
    for h in handles {
        assert_eq!(h.join().unwrap_or_default(), payload(&t, 1000));
    }
    assert_eq!(computed.load(std::sync::atomic::Ordering::SeqCst), 1);
}

//! Objects folders of older layouts: listed by ls, removed by gc (dry run: only reported), nothing
//! else in the root touched; and `Store::open_existing`, which finds a cache without making one.

mod common;

use std::fs;
use std::path::Path;

use common::{children, ok, put, task};
use reynolds_cache::{StaleLayout, Store};

fn store() -> (tempfile::TempDir, Store) {
    let dir = ok(tempfile::tempdir());
    let store = ok(Store::open(dir.path().join("cache")));
    (dir, store)
}

/// Write `bytes` at `path`, creating its folders; returns the byte count.
fn file(path: &Path, bytes: &[u8]) -> u64 {
    ok(fs::create_dir_all(path.parent().unwrap_or(path)));
    ok(fs::write(path, bytes));
    bytes.len() as u64
}

/// An `objects-v1` tree as version 1 of the tool left it: two entries in two shards and a stray
/// file in a shard. Returns its total file bytes.
fn old_layout(root: &Path) -> u64 {
    let v1 = root.join("objects-v1");
    let a = v1.join("ab").join(format!("ab{}", "0".repeat(62)));
    let b = v1.join("cd").join(format!("cd{}", "1".repeat(62)));
    file(&a.join("manifest.json"), b"{\"old\": true}")
        + file(&a.join("data.bin"), &[7; 1000])
        + file(&a.join("spectra/velocity.csv"), b"k,E\n1,2\n")
        + file(&b.join("manifest.json"), b"{}")
        + file(&b.join("data.bin"), &[1; 300])
        + file(&v1.join("cd").join("stray"), b"xyz")
}

/// What must survive any gc: a newer layout, names that are not `objects-v<digits>`, a file with
/// such a name and a symlink with one.
fn bystanders(root: &Path) -> Vec<std::path::PathBuf> {
    let kept = [
        "objects-v3/ab/k/data.bin",
        "objects-v1.bak/x",
        "objects-vx/x",
        "objects-v/x",
        "notes/objects-v1/x",
    ];
    for name in kept {
        file(&root.join(name), b"keep");
    }
    file(&root.join("objects-v0"), b"a file, not a layout");
    #[cfg(unix)]
    ok(std::os::unix::fs::symlink(
        root.join("notes"),
        root.join("objects-v00"),
    ));
    let mut paths: Vec<_> = kept.iter().map(|n| root.join(n)).collect();
    paths.extend([
        root.join("objects-v0"),
        root.join("objects-v00/objects-v1/x"),
    ]);
    paths
}

fn expected(bytes: u64) -> Vec<StaleLayout> {
    vec![StaleLayout {
        name: "objects-v1".into(),
        entries: 2,
        bytes,
    }]
}

#[test]
fn ls_lists_an_older_layout_as_stale_with_its_entries_and_bytes() {
    let (_d, s) = store();
    let current = put(&s, &task(1));
    let bytes = old_layout(s.root());
    bystanders(s.root());
    let listing = ok(s.ls());
    assert_eq!(listing.stale, expected(bytes));
    let keys: Vec<_> = listing.entries.iter().map(|e| e.key).collect();
    assert_eq!(keys, [current.key()], "old entries are not current ones");
    assert!(listing.broken.is_empty(), "{:?}", listing.broken);
    assert!(ok(s.verify(false)).is_clean(), "verify ignores old layouts");
}

#[test]
fn gc_dry_run_reports_an_older_layout_and_keeps_it() {
    let (_d, s) = store();
    let bytes = old_layout(s.root());
    let report = ok(s.gc(&[].into(), true));
    assert_eq!(report.stale, expected(bytes));
    assert_eq!(report.freed_bytes, 0, "no current entry was there");
    assert_eq!(
        ok(s.ls()).stale,
        expected(bytes),
        "dry run removed something"
    );
}

#[test]
fn gc_removes_older_layouts_and_nothing_else() {
    let (_d, s) = store();
    let kept = put(&s, &task(1));
    let dropped = put(&s, &task(2));
    let bytes = old_layout(s.root());
    let bystanders = bystanders(s.root());

    let report = ok(s.gc(&[kept.key()].into(), false));
    assert_eq!(report.stale, expected(bytes));
    assert_eq!(report.removed, [dropped.key()]);
    assert_eq!(report.freed_bytes, dropped.manifest().size());
    assert!(!s.root().join("objects-v1").exists());
    assert!(
        children(&s.root().join("staging-v1")).is_empty(),
        "trash left behind"
    );
    for path in &bystanders {
        assert!(path.exists(), "gc touched {}", path.display());
    }
    assert!(ok(s.get(&kept.key())).is_some(), "current entry removed");
    assert!(ok(s.verify(false)).is_clean());
    assert!(ok(s.ls()).stale.is_empty());
    assert!(ok(s.gc(&[kept.key()].into(), false)).stale.is_empty());
}

#[cfg(unix)]
#[test]
fn symlinks_in_an_older_layout_are_neither_followed_nor_their_targets_removed() {
    let (d, s) = store();
    let bytes = old_layout(s.root());
    let outside = d.path().join("precious");
    file(&outside.join("result.csv"), &[0; 5000]);
    let shard = s.root().join("objects-v1/ab");
    ok(std::os::unix::fs::symlink(&outside, shard.join("link")));
    ok(std::os::unix::fs::symlink(
        d.path().join("nowhere"),
        shard.join("dangling"),
    ));
    // Neither link is an entry or has bytes of its own to count.
    assert_eq!(ok(s.ls()).stale, expected(bytes));
    assert_eq!(ok(s.gc(&[].into(), false)).stale, expected(bytes));
    assert!(outside.join("result.csv").is_file(), "gc followed a link");
}

#[cfg(unix)]
#[test]
fn an_unreadable_part_of_an_older_layout_does_not_fail_ls() {
    use std::os::unix::fs::PermissionsExt;
    let (_d, s) = store();
    let bytes = old_layout(s.root());
    let locked = s.root().join("objects-v1/cd");
    let hidden = 300 + 2 + 3; // what the shard holds: b's files and the stray file
    ok(fs::set_permissions(
        &locked,
        fs::Permissions::from_mode(0o000),
    ));
    let readable = fs::read_dir(&locked).is_ok(); // root reads it anyway
    let listing = s.ls();
    ok(fs::set_permissions(
        &locked,
        fs::Permissions::from_mode(0o755),
    ));
    let stale = ok(listing).stale;
    if readable {
        assert_eq!(stale, expected(bytes));
    } else {
        assert_eq!(
            stale,
            [StaleLayout {
                name: "objects-v1".into(),
                entries: 1,
                bytes: bytes - hidden,
            }]
        );
    }
}

#[test]
fn open_existing_creates_nothing_where_there_is_no_cache() {
    let d = ok(tempfile::tempdir());
    let missing = d.path().join("none");
    assert!(ok(Store::open_existing(&missing)).is_none());
    assert!(!missing.exists(), "looking created the folder");

    let empty = d.path().join("empty");
    ok(fs::create_dir(&empty));
    assert!(ok(Store::open_existing(&empty)).is_none());
    assert!(children(&empty).is_empty(), "looking created folders");

    // Neither a newer layout nor other folders are a cache this version can use.
    let other = d.path().join("other");
    file(&other.join("objects-v3/ab/k/data.bin"), b"newer");
    file(&other.join("objects-v1.bak/x"), b"not a layout");
    assert!(ok(Store::open_existing(&other)).is_none());
    assert_eq!(children(&other).len(), 2);

    let plain = d.path().join("plain");
    file(&plain, b"a file");
    assert!(ok(Store::open_existing(&plain)).is_none());
}

#[test]
fn open_existing_opens_a_current_cache() {
    let (_d, s) = store();
    let e = put(&s, &task(1));
    let again = ok(Store::open_existing(s.root()));
    let again = again.unwrap_or_else(|| panic!("a v2 cache was not found"));
    assert!(ok(again.get(&e.key())).is_some());
}

#[test]
fn open_existing_opens_an_old_cache_so_it_can_be_collected() {
    let d = ok(tempfile::tempdir());
    let root = d.path().join("cache");
    let bytes = old_layout(&root);
    let s = ok(Store::open_existing(&root));
    let s = s.unwrap_or_else(|| panic!("a v1-only cache was not found"));
    assert_eq!(ok(s.ls()).stale, expected(bytes));
    assert_eq!(ok(s.gc(&[].into(), false)).stale, expected(bytes));
    assert!(ok(s.ls()).stale.is_empty());
    assert!(
        ok(Store::open_existing(&root)).is_some(),
        "once collected it is an empty cache of this layout"
    );
}

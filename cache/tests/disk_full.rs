//! A full disk (issue 4, item 4): a 1 MiB tmpfs mounted by the test gives a clear error and leaves
//! the cache valid. Skipped, with a message, where a tmpfs cannot be mounted (not root, no
//! CAP_SYS_ADMIN in a container).

// The skip message is printed by the mount helper, outside a test function.
#![allow(clippy::print_stdout)]

mod common;

use std::fs;
use std::io::Write;
use std::path::PathBuf;
use std::process::Command;
use std::sync::{Mutex, MutexGuard};

use common::{children, ok, payload, put, task};
use reynolds_cache::{Error, Lookup, Store};

/// One small disk at a time. Each test forks `mount`/`umount`, and a forked child holds a copy of
/// every open descriptor of this process until it execs; a file the other test just removed then
/// keeps its tmpfs pages for a moment, and "the space came back" fails about 1 run in 200.
static ONE_DISK: Mutex<()> = Mutex::new(());

/// A mounted tmpfs, unmounted on drop (before its temporary mount point is removed).
struct Small {
    mnt: PathBuf,
    _dir: tempfile::TempDir,
    _one: MutexGuard<'static, ()>,
}

impl Drop for Small {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.mnt).status();
    }
}

fn small_disk() -> Option<Small> {
    // A test that panicked while holding the disk poisons the lock; the next one still runs.
    let one = ONE_DISK
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let dir = ok(tempfile::tempdir());
    let mnt = dir.path().join("mnt");
    ok(fs::create_dir(&mnt));
    let out = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs"])
        .arg(&mnt)
        .output();
    match out {
        Ok(o) if o.status.success() => Some(Small {
            mnt,
            _dir: dir,
            _one: one,
        }),
        Ok(o) => {
            println!(
                "skipped: cannot mount a tmpfs: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            None
        }
        Err(e) => {
            println!("skipped: cannot run mount: {e}");
            None
        }
    }
}

fn assert_valid(store: &Store) {
    let report = ok(store.verify(false));
    assert!(report.is_clean(), "{:?}", report.problems);
    assert!(
        children(&store.root().join("staging-v1")).is_empty(),
        "staging debris"
    );
}

#[test]
fn a_file_larger_than_the_disk_gives_a_clear_error() {
    let Some(disk) = small_disk() else { return };
    let store = ok(Store::open(disk.mnt.join("cache")));
    let good = put(&store, &task(1));

    let Lookup::Miss(w) = ok(store.get_or_lock(&task(2))) else {
        panic!("hit")
    };
    let err = w.write("big.bin", &vec![7u8; 2 << 20]);
    let Err(err @ Error::DiskFull { .. }) = err else {
        panic!("expected DiskFull, got {err:?}")
    };
    let msg = err.to_string();
    assert!(
        msg.starts_with("no space left on the device while writing "),
        "{msg}"
    );
    assert!(
        msg.contains("big.bin") && msg.contains("cache is unchanged"),
        "{msg}"
    );
    drop(w);

    assert_valid(&store);
    assert_eq!(ok(good.read("data.bin")), payload(&task(1), 1000));
    assert!(ok(store.get(&task(2).key())).is_none());
    put(&store, &task(2)); // the space came back with the dropped writer
    assert_valid(&store);
}

#[test]
fn a_disk_that_fills_up_during_commit_leaves_the_cache_valid() {
    let Some(disk) = small_disk() else { return };
    let store = ok(Store::open(disk.mnt.join("cache")));
    put(&store, &task(10));

    // The data fit, then the disk fills before params.json and the manifest are written.
    let Lookup::Miss(w) = ok(store.get_or_lock(&task(11))) else {
        panic!("hit")
    };
    ok(w.write("data.bin", &payload(&task(11), 1000)));
    let filler = disk.mnt.join("filler");
    let mut f = ok(fs::File::create(&filler));
    while f.write_all(&[0u8; 4096]).is_ok() {}
    drop(f);
    let r = w.commit();
    assert!(
        matches!(r, Err(Error::DiskFull { .. })),
        "committed on a full disk: {r:?}"
    );
    assert_valid(&store);
    // And writers that start on a full disk fail cleanly too.
    for n in 12..15 {
        let Lookup::Miss(w) = ok(store.get_or_lock(&task(n))) else {
            panic!("hit")
        };
        let r = w
            .write("data.bin", &payload(&task(n), 1000))
            .and_then(|()| w.commit().map(drop));
        assert!(
            matches!(r, Err(Error::DiskFull { .. })),
            "stored on a full disk: {r:?}"
        );
        assert_valid(&store);
    }
    ok(fs::remove_file(&filler));
    for n in 11..15 {
        put(&store, &task(n));
    }
    assert_valid(&store);
    assert_eq!(ok(store.ls()).entries.len(), 5);
}

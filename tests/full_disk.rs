//! A disk that fills: a clear error and exit code 1, never a crash, and no partial file.
mod common;
use common::*;
use std::path::Path;
use std::process::Command;

/// A tmpfs of a few KiB mounted on a test's folder, unmounted on drop.
struct Tmpfs {
    dir: Scratch,
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&*self.dir).status();
    }
}

/// A `kib` KiB tmpfs, or `None` where this process may not mount one (not root, no
/// `CAP_SYS_ADMIN`).
fn tmpfs(name: &str, kib: usize) -> Option<Tmpfs> {
    mount(name, &format!("size={kib}k"))
}

/// A tmpfs mounted with `options`, or `None` (said, the test to be skipped) where this
/// process may not mount one.
fn mount(name: &str, options: &str) -> Option<Tmpfs> {
    let dir = scratch(name);
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", options, "tmpfs"])
        .arg(&*dir)
        .output()
        .is_ok_and(|o| o.status.success());
    if !mounted {
        eprintln!("skipped: this process may not mount a tmpfs");
    }
    mounted.then_some(Tmpfs { dir })
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

/// `mpirun -n 2 hlsm-par ARGS --out OUT`, with the room check skipped if `skip_check`
/// (HDF5 then meets the full disk) and no reserve kept for a fracture run's checkpoints.
fn run_into(out: &Path, skip_check: bool, args: &[&str]) -> std::process::Output {
    let mut c = mpirun();
    if skip_check {
        c.env("HLSM_PAR_SKIP_ROOM_CHECK", "1");
    }
    c.env("HLSM_PAR_DISK_RESERVE_MIB", "0")
        .args(["-n", "2", env!("CARGO_BIN_EXE_hlsm-par")])
        .args(args)
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap()
}

/// fracture_3pb's small lattice, 20 steps, with `method`, into `out` ([`run_into`]).
fn fracture_into(out: &Path, skip_check: bool, method: &str) -> std::process::Output {
    let args = ["fracture_3pb", "--lattice-size", "16", "--steps", "20"];
    run_into(
        out,
        skip_check,
        &[&args[..], &["--method", method]].concat(),
    )
}

#[test]
fn a_result_file_the_disk_has_no_room_for_is_an_error_not_a_crash() {
    // The beam's hlsm result file takes about 100 KiB (155 with the room kept for HDF5),
    // its summary a few.
    let Some(disk) = tmpfs("full-disk", 60) else {
        return;
    };
    let run =
        |out: &Path, skip_check: bool| run_into(out, skip_check, &["beam", "--method", "hlsm"]);
    // Refused before HDF5 makes the file.
    let out = disk.dir.join("checked");
    let r = run(&out, false);
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("beam_hlsm.h5: the disk is full (") && err.contains("not written"),
        "{err}"
    );
    assert_eq!(files_in(&out), ["beam_summary.json"], "{err}");
    std::fs::remove_dir_all(&out).unwrap();
    // HDF5 meets the full disk: its close fails, and its clean-up at MPI_Finalize crashed
    // on the file it kept open (signal 11, exit code 139).
    let out = disk.dir.join("unchecked");
    let r = run(&out, true);
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("beam_hlsm.h5: "), "{err}");
    // The partial file is gone, its blocks freed for the summary.
    assert_eq!(files_in(&out), ["beam_summary.json"], "{err}");
}

#[test]
fn a_fracture_time_series_the_disk_has_no_room_for_is_an_error_in_one_line() {
    // The checkpoints (about 20 KiB) fit, the time series (46 KiB, 112 with the room
    // kept for HDF5) does not.
    let Some(disk) = tmpfs("full-disk-fracture", 52) else {
        return;
    };
    let run = |out: &Path, skip_check: bool| fracture_into(out, skip_check, "lsm");
    for (skip_check, ends) in [
        (
            false,
            "the disk is full (20 KiB free, the file needs about 112 KiB): not written",
        ),
        // Written with parallel HDF5, as a single solve's file: MPI-IO's driver gives
        // HDF5 no reason, and says it itself.
        (true, "can't write data: file write failed"),
    ] {
        let out = disk
            .dir
            .join(if skip_check { "unchecked" } else { "checked" });
        let r = run(&out, skip_check);
        let err = text(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{err}");
        // HDF5's own message ran over two lines, with its driver's byte counts.
        let line = err
            .lines()
            .find(|l| l.starts_with("hlsm-par [rank 0]: output failed:"))
            .unwrap_or_else(|| panic!("{err}"));
        assert!(line.contains("/fracture_3pb_lsm_fracture.h5: "), "{err}");
        assert!(line.ends_with(ends), "{err}");
        assert!(!line.contains("bytes actually written"), "{err}");
        if skip_check {
            assert!(err.contains("No space left on device"), "{err}");
        }
        assert_eq!(
            files_in(&out),
            ["fracture_3pb_lsm_checkpoint", "fracture_3pb_summary.json"],
            "{err}"
        );
        std::fs::remove_dir_all(&out).unwrap();
    }
}

#[test]
fn a_checkpoint_and_then_the_summary_the_disk_has_no_room_for_are_said_in_that_order() {
    // Room for three files in all: the root, --out and the checkpoint folder; the
    // checkpoint's first file and then the summary find none.
    let Some(disk) = mount("full-inodes", "size=1m,nr_inodes=3") else {
        return;
    };
    let out = disk.dir.join("o");
    let r = fracture_into(&out, false, "lsm");
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("hlsm-par [rank 0]: "))
        .unwrap_or_else(|| panic!("{err}"));
    // It named the summary alone, and the checkpoint's failure only on standard output.
    let (cause, then) = line
        .split_once(" (and then ")
        .unwrap_or_else(|| panic!("{err}"));
    assert!(
        cause.ends_with("fracture_3pb_lsm_checkpoint/frame-000010.bin: cannot write: No space left on device (os error 28)"),
        "{err}"
    );
    assert!(
        then.starts_with("output failed: ") && then.contains("fracture_3pb_summary.json: "),
        "{err}"
    );
    assert_eq!(files_in(&out), Vec::<String>::new(), "{err}");
}

#[test]
fn a_disk_with_no_room_for_the_checkpoint_folders_is_a_full_disk_not_bad_input() {
    // Room for three files: the root, --out and fem's checkpoint folder; lsm's then
    // found none ("cannot create: No space left on device", exit 2, as if bad input).
    let Some(disk) = mount("no-folder-room", "size=1m,nr_inodes=3") else {
        return;
    };
    let out = disk.dir.join("o");
    let r = fracture_into(&out, false, "all");
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("output failed: ")
            && err.contains("_checkpoint: cannot create: No space left on device"),
        "{err}"
    );
    assert!(!out.exists(), "{err}");
    // Room for the first of --out's folders only, or for them but not a file in them: a
    // full disk too (it was exit 2, bad input), and the folders made removed (a run
    // left the first when it could not make the second, a study left all but its own);
    // for a study's folder as well.
    drop(disk);
    for (inodes, want) in [(2, "cannot create"), (3, "cannot write there")] {
        let Some(disk) = mount("no-file-room", &format!("size=1m,nr_inodes={inodes}")) else {
            return;
        };
        let out = disk.dir.join("o").join("a");
        for args in [
            &["beam", "--lattice-size", "2"][..],
            &["study", "layouts", "--quick"],
        ] {
            let r = run_into(&out, false, args);
            let err = text(&r.stderr);
            assert_eq!(r.status.code(), Some(1), "{args:?}: {err}");
            assert!(
                err.contains("output failed: --out ")
                    && err.contains(&format!("{want}: No space left on device")),
                "{inodes} inodes, {args:?}: {err}"
            );
            assert_eq!(
                files_in(&disk.dir),
                Vec::<String>::new(),
                "{inodes} inodes, {args:?}: {err}"
            );
        }
    }
}

#[test]
fn the_room_a_result_file_is_given_is_at_least_its_size() {
    // The count missed the displacement's third column (8 bytes a particle), more than
    // the slack for HDF5's structures from about 7000 particles: the check let a run
    // start that HDF5 then could not finish.
    let out = scratch("room-estimate");
    let o = out.to_str().unwrap();
    for method in ["fem", "hlsm"] {
        let r = mpirun()
            .args([
                "-n",
                "2",
                env!("CARGO_BIN_EXE_hlsm-par"),
                "beam",
                "--method",
                method,
            ])
            .args(["--lattice-size", "0.1", "--out", o])
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", text(&r.stderr));
        let run = &summary(&out.join("beam_summary.json")).runs[0];
        assert!(run.particles > 30_000, "{}", run.particles);
        let size = std::fs::metadata(out.join(format!("beam_{method}.h5")))
            .unwrap()
            .len();
        let room =
            hlsm_par::io::hdf5::result_file_bytes(run.particles, run.triangles, method == "hlsm");
        assert!(size <= room, "{method}: {size} bytes in a room of {room}");
    }
}

//! The HDF5 result file (layout in the README):
//! `/mesh/points` (n x 2), `/mesh/triangles` (m x 3), `/fields/displacement` (n x 3, uz = 0),
//! `/fields/strain`, `/fields/stress` (n x 3), `/fields/general_dofs` (n x 2, hlsm), and
//! run metadata as root attributes. It is written with parallel HDF5 (MPI-IO): every
//! rank writes its block of the rows in the original particle and triangle order, so the
//! file is the same whatever the number of ranks.

use crate::fields::Fields;
use hdf5::types::VarLenUnicode;
use hdf5::{Hyperslab, Selection, SliceOrIndex};
use mpi::collective::SystemOperation;
use mpi::traits::*;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// A metadata attribute value.
#[derive(Clone, Debug)]
pub enum Attr {
    /// A number.
    Number(f64),
    /// An integer.
    Integer(i64),
    /// A string.
    Text(String),
}

fn write_attrs(at: &hdf5::Location, attrs: &[(String, Attr)]) -> hdf5::Result<()> {
    for (name, value) in attrs {
        match value {
            Attr::Number(v) => at
                .new_attr::<f64>()
                .create(name.as_str())?
                .write_scalar(v)?,
            Attr::Integer(v) => at
                .new_attr::<i64>()
                .create(name.as_str())?
                .write_scalar(v)?,
            Attr::Text(s) => {
                let s: VarLenUnicode =
                    s.parse().map_err(|e| hdf5::Error::from(format!("{e:?}")))?;
                at.new_attr::<VarLenUnicode>()
                    .create(name.as_str())?
                    .write_scalar(&s)?
            }
        }
    }
    Ok(())
}

/// The mesh rows of the result file one rank writes: its block of the particles and of
/// the triangles, in the original numbering, and the sizes of the whole.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshRows {
    /// Particles in all.
    pub particles: usize,
    /// Triangles in all.
    pub triangles: usize,
    /// The first particle of the block.
    pub first_point: usize,
    /// The block's coordinates (x, y per particle).
    pub points: Vec<f64>,
    /// The first triangle of the block.
    pub first_triangle: usize,
    /// The block's triangles (three particles each, original numbering).
    pub vertices: Vec<i64>,
}

/// The first failure of this rank's own (independent) writes: kept, not returned at
/// once, so this rank still takes part in every collective create and the close.
#[derive(Default)]
struct Writes {
    failed: Option<hdf5::Error>,
}

impl Writes {
    /// A `rows x cols` dataset (created by all ranks together) of which this rank
    /// writes rows `start..` from `data`.
    fn slab<T: hdf5::H5Type>(
        &mut self,
        group: &hdf5::Group,
        name: &str,
        shape: [usize; 2],
        start: usize,
        data: &[T],
    ) -> hdf5::Result<hdf5::Dataset> {
        let ds = group.new_dataset::<T>().shape(shape).create(name)?;
        let rows = data.len() / shape[1];
        if rows > 0 && self.failed.is_none() {
            let selection = Selection::from(Hyperslab::from(vec![
                SliceOrIndex::from(start..start + rows),
                SliceOrIndex::from(0..shape[1]),
            ]));
            let written = ndarray::ArrayView2::from_shape((rows, shape[1]), data)
                .map_err(|e| hdf5::Error::from(e.to_string()))
                .and_then(|view| ds.as_writer().write_slice(view, selection));
            self.failed = written.err();
        }
        Ok(ds)
    }
}

/// Writes the result file's contents into `file`; its handles (groups, datasets) close
/// on return, the file's own stays open.
fn write_contents(
    file: &hdf5::File,
    mesh: &MeshRows,
    fields: &Fields,
    attrs: &[(String, Attr)],
) -> hdf5::Result<()> {
    assert_eq!(
        fields.displacement.len() * 2,
        mesh.points.len(),
        "fields of this rank's rows"
    );
    let (n, m) = (mesh.particles, mesh.triangles);
    let mut w = Writes::default();
    let group = file.create_group("mesh")?;
    w.slab(&group, "points", [n, 2], mesh.first_point, &mesh.points)?;
    w.slab(
        &group,
        "triangles",
        [m, 3],
        mesh.first_triangle,
        &mesh.vertices,
    )?;
    let f = file.create_group("fields")?;
    let start = mesh.first_point;
    w.slab(
        &f,
        "displacement",
        [n, 3],
        start,
        &with_zero_z(fields.displacement.as_flattened()),
    )?;
    let recovery: VarLenUnicode = crate::names::Named::name(fields.recovery)
        .parse()
        .expect("a recovery name is valid unicode");
    for (name, data) in [("strain", &fields.strain), ("stress", &fields.stress)] {
        w.slab(&f, name, [n, 3], start, &data.concat())?
            .new_attr::<VarLenUnicode>()
            .create("recovery")?
            .write_scalar(&recovery)?;
    }
    if let Some(g) = &fields.general_dofs {
        w.slab(&f, "general_dofs", [n, 2], start, &g.concat())?;
    }
    write_attrs(file, attrs)?;
    w.failed.map_or(Ok(()), Err)
}

/// Set once HDF5 failed to close a file (a full disk: the data it must flush at the close
/// has nowhere to go). The file then stays open inside HDF5, and HDF5's own clean-up at
/// `MPI_Finalize` crashes on it (signal 11), so the process must end without it.
static UNCLOSED: AtomicBool = AtomicBool::new(false);

/// Whether HDF5 holds a file it could not close: the process must then end by
/// `MPI_Abort`, not `MPI_Finalize` (whose HDF5 clean-up crashes on such a file).
pub fn holds_unclosed_file() -> bool {
    UNCLOSED.load(Ordering::Relaxed)
}

/// Closes `file`, noting a failure ([`holds_unclosed_file`]).
fn close(file: hdf5::File) -> hdf5::Result<()> {
    let closed = file.close();
    if closed.is_err() {
        UNCLOSED.store(true, Ordering::Relaxed);
    }
    closed
}

/// Removes the temporary file `tmp` of a failed parallel write (rank 0). Emptied first:
/// a file HDF5 keeps open after a failed write keeps its blocks until the process ends,
/// and the summary still needs room.
pub fn discard(tmp: &Path) {
    let _ = std::fs::OpenOptions::new()
        .write(true)
        .open(tmp)
        .and_then(|f| f.set_len(0));
    let _ = std::fs::remove_file(tmp);
}

/// Bytes of HDF5's own structures in a result file beyond its datasets' data (measured:
/// about 10 KiB), with room to spare.
const FILE_OVERHEAD: u64 = 64 << 10;

/// The bytes of the result file of `particles` and `triangles`: its datasets' data
/// (points, displacement, strain, stress and hlsm's general DOFs per particle, three
/// vertices per triangle) and HDF5's structures.
pub fn result_file_bytes(particles: usize, triangles: usize, general_dofs: bool) -> u64 {
    let per_particle = 2 + 3 + 3 + 3 + 2 * u64::from(general_dofs);
    8 * (per_particle * particles as u64 + 3 * triangles as u64) + FILE_OVERHEAD
}

/// An HDF5 error in one line: HDF5's own message up to its file-driver details (a time,
/// descriptor and byte counts, over two lines), with the system's reason if it gave one.
fn one_line(e: &hdf5::Error) -> String {
    let m = e.to_string();
    let reason = m
        .split("error message = '")
        .nth(1)
        .and_then(|r| r.split('\'').next());
    let head = m.split(": time = ").next().unwrap_or(&m);
    let head = head.split_whitespace().collect::<Vec<_>>().join(" ");
    match reason {
        Some(r) => format!("{head} ({r})"),
        None => head,
    }
}

/// Set (to anything), a result file is written without `check_room`: how the tests
/// make HDF5 meet a full disk.
pub const SKIP_ROOM_CHECK: &str = "HLSM_PAR_SKIP_ROOM_CHECK";

/// An error naming `shown` unless the file system of `path` has room for `bytes`; rank 0
/// asks and every rank gets its verdict (a rank that refused alone would leave the others
/// in the collective create).
fn check_room<C: Communicator>(
    comm: &C,
    path: &Path,
    shown: &Path,
    bytes: u64,
) -> Result<(), String> {
    let mut free = if comm.rank() == 0 {
        free_bytes(path)
    } else {
        0
    };
    comm.process_at_rank(0).broadcast_into(&mut free);
    room_for(shown, bytes, free)
}

/// Bytes free on the file system of `path` (the most there can be if it cannot say, or
/// the tests skip the check: [`SKIP_ROOM_CHECK`]).
fn free_bytes(path: &Path) -> u64 {
    let folder = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    match std::env::var_os(SKIP_ROOM_CHECK) {
        Some(_) => u64::MAX,
        None => crate::petsc::free_disk_bytes(folder).unwrap_or(u64::MAX),
    }
}

/// An error naming `shown` unless `free` bytes hold `bytes`.
fn room_for(shown: &Path, bytes: u64, free: u64) -> Result<(), String> {
    if free >= bytes {
        return Ok(());
    }
    Err(format!(
        "{}: the disk is full ({} KiB free, the file needs about {} KiB): not written",
        shown.display(),
        free >> 10,
        bytes.div_ceil(1 << 10)
    ))
}

/// Creates the file at `path` on `comm` and writes it; the ranks close it together,
/// unless a rank's writes failed (a full disk). Parallel HDF5 then falls out of step in
/// the close, which flushes what it holds: one rank waited in a barrier while another
/// truncated the file (a hang), or the close failed and HDF5's clean-up at
/// `MPI_Finalize` crashed on the file it kept open. So such a file is left open
/// ([`holds_unclosed_file`]), for the process to end without that clean-up.
fn write_parallel_file<C: Communicator>(
    comm: &C,
    path: &Path,
    mesh: &MeshRows,
    fields: &Fields,
    attrs: &[(String, Attr)],
) -> hdf5::Result<()> {
    let file = hdf5::File::with_options()
        .with_fapl(|p| p.mpio(comm.as_raw(), None))
        .create(path)?;
    let written = write_contents(&file, mesh, fields, attrs);
    finish_parallel(comm, file, written)
}

/// The longest path a file written with parallel HDF5 may have. Open MPI's MPI-IO
/// (4.1) tests file locking on `PATH.locktest.RANK` in a buffer of 256 bytes, and
/// aborted the job on a longer one ("buffer overflow detected"); the file is opened
/// under its temporary name, which adds `.partial-` and up to 10 digits.
pub const MAX_PARALLEL_PATH_BYTES: usize = 255 - ".locktest.".len() - 10 - ".partial-".len() - 10;

/// Checks, before anything is made, that a result file at `path` can be written with
/// parallel HDF5 ([`MAX_PARALLEL_PATH_BYTES`]); `flag` names the option that placed it.
pub fn check_parallel_path(flag: &str, folder: &Path, path: &Path) -> Result<(), String> {
    let long = path.as_os_str().len();
    if long > MAX_PARALLEL_PATH_BYTES {
        return Err(format!(
            "{flag} {}: the result file {} would have a path of {long} bytes, longer than the {MAX_PARALLEL_PATH_BYTES} that parallel HDF5 opens (Open MPI's MPI-IO): give a shorter folder",
            folder.display(),
            path.display()
        ));
    }
    Ok(())
}

/// Writes the result file at `path` with parallel HDF5 on `comm`. Every rank calls it
/// with its block of the `mesh` and the `fields` of those particles; the file, its
/// datasets and attributes are created collectively (`attrs` the same on every rank),
/// and each rank writes its rows. Errors name `shown` (the file's final name when `path`
/// is a temporary one); a file system without room for it is refused before it is made.
pub fn write_parallel<C: Communicator>(
    comm: &C,
    path: &Path,
    shown: &Path,
    mesh: &MeshRows,
    fields: &Fields,
    attrs: &[(String, Attr)],
) -> Result<(), String> {
    let bytes = result_file_bytes(
        mesh.particles,
        mesh.triangles,
        fields.general_dofs.is_some(),
    );
    check_room(comm, path, shown, bytes)?;
    write_parallel_file(comm, path, mesh, fields, attrs)
        .map_err(|e| format!("{}: {}", shown.display(), one_line(&e)))
}

/// This rank's rows of one frame of a time series: its group name, its block of the
/// displacement (particles x 2) and of the intact flags of the bond pieces (triangles x
/// 3, 1 intact, 0 broken), with scalar attributes (the same on every rank).
pub struct FrameRows {
    /// Group under `/frames`.
    pub name: String,
    /// The block's displacement per particle.
    pub displacement: Vec<f64>,
    /// The block's intact flags per triangle piece.
    pub intact: Vec<u8>,
    /// Attributes of the group (step, deflection, load).
    pub attrs: Vec<(String, Attr)>,
}

/// A time-series file: `/mesh` once, per frame `/frames/NAME/displacement` (n x 2),
/// `/frames/NAME/intact` (m x 3) and `/frames/NAME/intact_pieces` (m, 0 to 3), the
/// `results` datasets (name, columns, data: rank 0's rows) under `/results`, and root
/// attributes; written with parallel HDF5, each rank its block of the rows.
pub struct SeriesRows<'a> {
    /// This rank's block of the mesh.
    pub mesh: &'a MeshRows,
    /// Extra datasets under `/results`: name, columns, and the data, the same on every
    /// rank (rank 0 writes it).
    pub results: Vec<(String, usize, Vec<f64>)>,
    /// Root attributes (the same on every rank).
    pub attrs: Vec<(String, Attr)>,
}

fn write_series_contents<C: Communicator>(
    comm: &C,
    file: &hdf5::File,
    series: &SeriesRows<'_>,
    frames: &mut dyn Iterator<Item = FrameRows>,
) -> hdf5::Result<()> {
    let mesh = series.mesh;
    let (n, m) = (mesh.particles, mesh.triangles);
    let mut w = Writes::default();
    let group = file.create_group("mesh")?;
    w.slab(&group, "points", [n, 2], mesh.first_point, &mesh.points)?;
    let first = mesh.first_triangle;
    w.slab(&group, "triangles", [m, 3], first, &mesh.vertices)?;
    let group = file.create_group("frames")?;
    for f in frames {
        if let Err(e) = write_frame(&group, mesh, &f, &mut w) {
            w.failed.get_or_insert(e);
        }
        // Every rank leaves at the same frame (the frames come from rank 0 one at a time:
        // a rank that left alone would leave its blocks unsent, and the others waiting).
        let mut any = false;
        comm.all_reduce_into(&w.failed.is_some(), &mut any, SystemOperation::logical_or());
        if any {
            return Err(w
                .failed
                .unwrap_or_else(|| "another rank's write failed".into()));
        }
    }
    let results = file.create_group("results")?;
    for (name, cols, data) in &series.results {
        let rows = data.len() / cols;
        let mine: &[f64] = if comm.rank() == 0 { data } else { &[] };
        w.slab(&results, name, [rows, *cols], 0, mine)?;
    }
    write_attrs(file, &series.attrs)?;
    w.failed.map_or(Ok(()), Err)
}

/// Rows `ux, uy` as `ux, uy, 0`: displacements are written with three components, as
/// DOLFINx writes a 2D vector, because ParaView's Xdmf3 readers keep the columns as they
/// are and Warp By Vector takes three (on two, ParaView 5.11 aborts).
fn with_zero_z(xy: &[f64]) -> Vec<f64> {
    xy.chunks_exact(2).flat_map(|u| [u[0], u[1], 0.0]).collect()
}

/// Writes one frame's group and this rank's rows of it into `group`.
fn write_frame(
    group: &hdf5::Group,
    mesh: &MeshRows,
    f: &FrameRows,
    w: &mut Writes,
) -> hdf5::Result<()> {
    let (n, m, first) = (mesh.particles, mesh.triangles, mesh.first_triangle);
    let g = group.create_group(&f.name)?;
    w.slab(
        &g,
        "displacement",
        [n, 3],
        mesh.first_point,
        &with_zero_z(&f.displacement),
    )?;
    w.slab(&g, "intact", [m, 3], first, &f.intact)?;
    let count: Vec<u8> = f.intact.chunks(3).map(|c| c.iter().sum()).collect();
    w.slab(&g, "intact_pieces", [m, 1], first, &count)?;
    write_attrs(&g, &f.attrs)
}

/// Writes the time series at `path` with parallel HDF5 on `comm`, reading its `count`
/// frames one at a time (every rank takes each frame's rows together); errors name
/// `shown` (its final name), and a file system without room for it is refused before it
/// is made. The ranks close the file together unless a write failed (see
/// [`write_parallel`]).
pub fn write_series<C: Communicator>(
    comm: &C,
    path: &Path,
    shown: &Path,
    series: &SeriesRows<'_>,
    count: usize,
    frames: &mut dyn Iterator<Item = FrameRows>,
) -> Result<(), String> {
    let bytes = series_file_bytes(series, count);
    check_room(comm, path, shown, bytes)?;
    let h = |e: hdf5::Error| format!("{}: {}", shown.display(), one_line(&e));
    let file = hdf5::File::with_options()
        .with_fapl(|p| p.mpio(comm.as_raw(), None))
        .create(path)
        .map_err(h)?;
    let written = write_series_contents(comm, &file, series, frames);
    finish_parallel(comm, file, written).map_err(h)
}

/// The end of a file every rank wrote: closed together, or, if any rank's write failed,
/// left open ([`holds_unclosed_file`]).
fn finish_parallel<C: Communicator>(
    comm: &C,
    file: hdf5::File,
    written: hdf5::Result<()>,
) -> hdf5::Result<()> {
    let mut failed = false;
    comm.all_reduce_into(
        &written.is_err(),
        &mut failed,
        SystemOperation::logical_or(),
    );
    if failed {
        std::mem::forget(file);
        UNCLOSED.store(true, Ordering::Relaxed);
        return written.and(Err("another rank's write failed".into()));
    }
    let closed = close(file);
    written.and(closed)
}

/// The bytes of a time-series file of `series` with `frames` frames: the mesh, per frame
/// the displacement (three values of 8 bytes a particle) and the intact pieces (a byte
/// each, and their count per triangle), the results, and HDF5's structures per group.
fn series_file_bytes(series: &SeriesRows<'_>, frames: usize) -> u64 {
    let (n, m) = (series.mesh.particles as u64, series.mesh.triangles as u64);
    let results: u64 = series.results.iter().map(|r| 8 * r.2.len() as u64).sum();
    let frame = 24 * n + 4 * m + FILE_OVERHEAD / 8;
    16 * n + 24 * m + results + frames as u64 * frame + FILE_OVERHEAD
}

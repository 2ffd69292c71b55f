//! The HDF5 result file (layout in the README):
//! `/mesh/points` (n x 2), `/mesh/triangles` (m x 3), `/fields/displacement` (n x 2),
//! `/fields/strain`, `/fields/stress` (n x 3), `/fields/general_dofs` (n x 2, hlsm), and
//! run metadata as root attributes. It is written with parallel HDF5 (MPI-IO): every
//! rank writes its block of the rows in the original particle and triangle order, so the
//! file is the same whatever the number of ranks.

use crate::fields::Fields;
use crate::lattice::Lattice;
use hdf5::types::VarLenUnicode;
use hdf5::{Hyperslab, Selection, SliceOrIndex};
use mpi::raw::AsRaw;
use std::path::Path;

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

fn dataset(group: &hdf5::Group, name: &str, cols: usize, data: &[f64]) -> hdf5::Result<()> {
    group
        .new_dataset::<f64>()
        .shape([data.len() / cols, cols])
        .create(name)?
        .write_raw(data)
}

fn write_mesh(file: &hdf5::File, lattice: &Lattice) -> hdf5::Result<()> {
    let mesh = file.create_group("mesh")?;
    let points: Vec<f64> = lattice.points.iter().flatten().copied().collect();
    dataset(&mesh, "points", 2, &points)?;
    let tris: Vec<i64> = lattice
        .triangles
        .iter()
        .flatten()
        .map(|&p| p as i64)
        .collect();
    mesh.new_dataset::<i64>()
        .shape([lattice.triangles.len(), 3])
        .create("triangles")?
        .write_raw(&tris[..])
}

fn write_attrs(file: &hdf5::File, attrs: &[(String, Attr)]) -> hdf5::Result<()> {
    for (name, value) in attrs {
        match value {
            Attr::Number(v) => file
                .new_attr::<f64>()
                .create(name.as_str())?
                .write_scalar(v)?,
            Attr::Integer(v) => file
                .new_attr::<i64>()
                .create(name.as_str())?
                .write_scalar(v)?,
            Attr::Text(s) => {
                let s: VarLenUnicode =
                    s.parse().map_err(|e| hdf5::Error::from(format!("{e:?}")))?;
                file.new_attr::<VarLenUnicode>()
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

fn write_parallel_file<C: AsRaw<Raw = mpi::ffi::MPI_Comm>>(
    comm: &C,
    path: &Path,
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
    let file = hdf5::File::with_options()
        .with_fapl(|p| p.mpio(comm.as_raw(), None))
        .create(path)?;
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
        [n, 2],
        start,
        &fields.displacement.concat(),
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
    write_attrs(&file, attrs)?;
    // The handles close, all ranks together, on return.
    w.failed.map_or(Ok(()), Err)
}

/// Writes the result file at `path` with parallel HDF5 on `comm`. Every rank calls it
/// with its block of the `mesh` and the `fields` of those particles; the file, its
/// datasets and attributes are created collectively (`attrs` the same on every rank),
/// and each rank writes its rows.
pub fn write_parallel<C: AsRaw<Raw = mpi::ffi::MPI_Comm>>(
    comm: &C,
    path: &Path,
    mesh: &MeshRows,
    fields: &Fields,
    attrs: &[(String, Attr)],
) -> Result<(), String> {
    write_parallel_file(comm, path, mesh, fields, attrs)
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// One frame of a time series: its group name, the displacement (n x 2) and the intact
/// flags of the bond pieces (m x 3, 1 intact, 0 broken), with scalar attributes.
pub struct Frame {
    /// Group under `/frames`.
    pub name: String,
    /// Displacement per particle.
    pub displacement: Vec<f64>,
    /// Intact flags per triangle piece.
    pub intact: Vec<u8>,
    /// Attributes of the group (step, deflection, load).
    pub attrs: Vec<(String, f64)>,
}

/// A time-series file: `/mesh` once, per frame `/frames/NAME/displacement` (n x 2),
/// `/frames/NAME/intact` (m x 3) and `/frames/NAME/intact_pieces` (m, 0 to 3), the
/// `series` datasets (name, columns, data) under `/results`, and root attributes.
pub struct Series<'a> {
    /// The lattice.
    pub lattice: &'a Lattice,
    /// Extra datasets under `/results`.
    pub results: Vec<(String, usize, Vec<f64>)>,
    /// Root attributes.
    pub attrs: Vec<(String, Attr)>,
}

fn write_series_file(
    path: &Path,
    series: &Series<'_>,
    frames: &mut dyn Iterator<Item = Result<Frame, String>>,
) -> Result<(), String> {
    let h = |e: hdf5::Error| format!("{}: {e}", path.display());
    let file = hdf5::File::create(path).map_err(h)?;
    write_mesh(&file, series.lattice).map_err(h)?;
    let group = file.create_group("frames").map_err(h)?;
    let m = series.lattice.triangles.len();
    for frame in frames {
        let f = frame?;
        let g = group.create_group(&f.name).map_err(h)?;
        dataset(&g, "displacement", 2, &f.displacement).map_err(h)?;
        let write_u8 = |name: &str, cols: usize, data: &[u8]| {
            g.new_dataset::<u8>()
                .shape([m, cols])
                .create(name)?
                .write_raw(data)
        };
        write_u8("intact", 3, &f.intact).map_err(h)?;
        let count: Vec<u8> = f.intact.chunks(3).map(|c| c.iter().sum()).collect();
        write_u8("intact_pieces", 1, &count).map_err(h)?;
        for (k, v) in &f.attrs {
            g.new_attr::<f64>()
                .create(k.as_str())
                .and_then(|a| a.write_scalar(v))
                .map_err(h)?;
        }
    }
    let results = file.create_group("results").map_err(h)?;
    for (name, cols, data) in &series.results {
        dataset(&results, name, *cols, data).map_err(h)?;
    }
    write_attrs(&file, &series.attrs).map_err(h)
}

/// Stages the time-series file at `path` in `files`, reading the frames one at a time.
pub fn write_series(
    files: &mut super::FileSet,
    path: &Path,
    series: &Series<'_>,
    frames: &mut dyn Iterator<Item = Result<Frame, String>>,
) -> Result<(), String> {
    files.stage(path, |tmp| write_series_file(tmp, series, frames))
}

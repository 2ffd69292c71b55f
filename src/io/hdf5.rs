//! The HDF5 result file (layout in the README):
//! `/mesh/points` (n x 2), `/mesh/triangles` (m x 3), `/fields/displacement` (n x 2),
//! `/fields/strain`, `/fields/stress` (n x 3), `/fields/general_dofs` (n x 2, hlsm), and
//! run metadata as root attributes.

use crate::fields::Fields;
use crate::lattice::Lattice;
use hdf5::types::VarLenUnicode;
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

fn write_file(
    path: &Path,
    lattice: &Lattice,
    fields: &Fields,
    attrs: &[(String, Attr)],
) -> hdf5::Result<()> {
    let file = hdf5::File::create(path)?;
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
        .write_raw(&tris[..])?;
    let f = file.create_group("fields")?;
    dataset(&f, "displacement", 2, &fields.displacement.concat())?;
    dataset(&f, "strain", 3, &fields.strain.concat())?;
    dataset(&f, "stress", 3, &fields.stress.concat())?;
    if let Some(g) = &fields.general_dofs {
        dataset(&f, "general_dofs", 2, &g.concat())?;
    }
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

/// Stages the result file at `path` in `files`.
pub fn write(
    files: &mut super::FileSet,
    path: &Path,
    lattice: &Lattice,
    fields: &Fields,
    attrs: &[(String, Attr)],
) -> Result<(), String> {
    files.stage(path, |tmp| {
        write_file(tmp, lattice, fields, attrs).map_err(|e| format!("{}: {e}", path.display()))
    })
}

//! XDMF 3 companion of the HDF5 file, so ParaView opens the particles, triangles and fields.

/// XDMF text describing the HDF5 file `h5_name` (a name relative to the XDMF file).
pub fn describe(h5_name: &str, particles: usize, triangles: usize, has_general: bool) -> String {
    let item = |path: &str, cols: usize, rows: usize, number: &str| {
        format!(
            "<DataItem Dimensions=\"{rows} {cols}\" NumberType=\"{number}\" Precision=\"8\" Format=\"HDF\">{h5_name}:{path}</DataItem>"
        )
    };
    let attribute = |name: &str, path: &str, cols: usize| {
        // (xx, yy, xy) triples are shown as 3-component vectors: XDMF has no 2D tensor type.
        format!(
            "      <Attribute Name=\"{name}\" AttributeType=\"Vector\" Center=\"Node\">\n        {}\n      </Attribute>\n",
            item(path, cols, particles, "Float")
        )
    };
    let mut fields = attribute("displacement", "/fields/displacement", 3);
    fields += &attribute("strain", "/fields/strain", 3);
    fields += &attribute("stress", "/fields/stress", 3);
    if has_general {
        fields += &attribute("general_dofs", "/fields/general_dofs", 2);
    }
    format!(
        r#"<?xml version="1.0" ?>
<Xdmf Version="3.0">
  <Domain>
    <Grid Name="lattice" GridType="Uniform">
      <Topology TopologyType="Triangle" NumberOfElements="{triangles}">
        {topo}
      </Topology>
      <Geometry GeometryType="XY">
        {geo}
      </Geometry>
{fields}    </Grid>
  </Domain>
</Xdmf>
"#,
        topo = item("/mesh/triangles", 3, triangles, "Int"),
        geo = item("/mesh/points", 2, particles, "Float"),
    )
}

/// XDMF text of a time series in `h5_name` (see [`crate::io::hdf5::SeriesRows`]): a temporal
/// collection with one grid per frame `(group name, time)`, the mesh shared, so ParaView
/// plays the frames. The time is the applied displacement.
pub fn describe_series(
    h5_name: &str,
    particles: usize,
    triangles: usize,
    frames: &[(String, f64)],
) -> String {
    let item = |path: &str, rows: usize, cols: usize, number: &str, precision: usize| {
        format!(
            "<DataItem Dimensions=\"{rows} {cols}\" NumberType=\"{number}\" Precision=\"{precision}\" Format=\"HDF\">{h5_name}:{path}</DataItem>"
        )
    };
    let mut grids = String::new();
    for (name, time) in frames {
        let g = format!("/frames/{name}");
        grids += &format!(
            r#"      <Grid Name="{name}" GridType="Uniform">
        <Time Value="{time}"/>
        <Topology TopologyType="Triangle" NumberOfElements="{triangles}">
          {topo}
        </Topology>
        <Geometry GeometryType="XY">
          {geo}
        </Geometry>
        <Attribute Name="displacement" AttributeType="Vector" Center="Node">
          {u}
        </Attribute>
        <Attribute Name="intact_pieces" AttributeType="Scalar" Center="Cell">
          {pieces}
        </Attribute>
        <Attribute Name="intact" AttributeType="Vector" Center="Cell">
          {intact}
        </Attribute>
      </Grid>
"#,
            topo = item("/mesh/triangles", triangles, 3, "Int", 8),
            geo = item("/mesh/points", particles, 2, "Float", 8),
            u = item(&format!("{g}/displacement"), particles, 3, "Float", 8),
            pieces = item(&format!("{g}/intact_pieces"), triangles, 1, "UChar", 1),
            intact = item(&format!("{g}/intact"), triangles, 3, "UChar", 1),
        );
    }
    format!(
        r#"<?xml version="1.0" ?>
<Xdmf Version="3.0">
  <Domain>
    <Grid Name="fracture" GridType="Collection" CollectionType="Temporal">
{grids}    </Grid>
  </Domain>
</Xdmf>
"#
    )
}

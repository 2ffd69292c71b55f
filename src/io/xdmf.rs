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
    let mut fields = attribute("displacement", "/fields/displacement", 2);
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

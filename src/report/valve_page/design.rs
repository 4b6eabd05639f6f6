//! The valve page's design section (`mrbench valve --design`): the design's parameters, how its
//! mesh was made, and the mesh's error of |B| at the channel centre from the h/2 mesh.

use crate::report::html::{Page, esc};
use crate::valve::design::DesignRecord;

/// The section, where the run is a design's.
pub fn section(page: &mut Page, design: Option<&DesignRecord>) {
    let Some(d) = design else { return };
    let k = &d.check;
    page.heading("The design and its mesh");
    page.para(&format!(
        "Design <code>{}</code> ({} family): the scene is built in memory on a mesh made by <b>{}</b> in {:.2} s, {} nodes and {} \
triangles. The same design meshed again with every element size halved has {} nodes; at {:.3} A, |B| at ({:.3}, {:.3}) mm is {:.5} T \
on the mesh and {:.5} T on the h/2 mesh, a change of {:.1e}: <b>the mesh's error of B there is about {:.1e}</b>, twice the change, as \
P1's B converges as h (the h/2 check took {:.1} s).",
        esc(&d.design),
        d.family,
        k.mesh.mesher.name(),
        k.mesh.seconds,
        k.mesh.nodes,
        k.mesh.triangles,
        k.fine_mesh.nodes,
        k.current_a,
        k.point_m[0] * 1e3,
        k.point_m[1] * 1e3,
        k.b_t,
        k.b_fine_t,
        k.relative_change,
        k.estimated_relative_error,
        k.seconds
    ));
    let rows: Vec<Vec<String>> = d
        .parameters
        .iter()
        .map(|(name, v, what)| vec![format!("<code>{name}</code>"), format!("{:.4}", v * 1e3), esc(what)])
        .collect();
    page.table(&["parameter", "mm", "what it is"], &rows);
}

//! Triangle meshes from OBJ text, for the browser as plain buffers.
//!
//! meshcat's own OBJ path (`_meshfile_geometry`) merges an OBJ's parts in the browser and
//! fails when they differ in attributes (the Panda's link meshes mix parts with and
//! without normals). Parsing here (tobj) and sending positions, normals and indices
//! always works and lets the test suite check what is drawn.

use crate::error::{Result, ViewerError};

/// One indexed triangle mesh: vertex positions (m) and unit normals, and triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct TriangleMesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

impl TriangleMesh {
    /// Every part of the OBJ text `text` (`name` labels errors), triangulated and merged;
    /// parts without normals get area-weighted vertex normals.
    ///
    /// ```
    /// let m = ambient_viewer::mesh::TriangleMesh::from_obj(
    ///     "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "tri.obj").unwrap();
    /// assert_eq!(m.triangles, vec![[0, 1, 2]]);
    /// assert_eq!(m.normals[0], [0.0, 0.0, 1.0]);
    /// ```
    pub fn from_obj(text: &str, name: &str) -> Result<Self> {
        let options = tobj::LoadOptions {
            single_index: true,
            triangulate: true,
            ignore_points: true,
            ignore_lines: true,
        };
        let (models, _) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |_| {
            // Materials come from the view's style, not the .mtl files.
            Err(tobj::LoadError::OpenFileFailed)
        })
        .map_err(|e| ViewerError::invalid(name, "<obj>", "", e.to_string()))?;
        let mut out = TriangleMesh {
            positions: Vec::new(),
            normals: Vec::new(),
            triangles: Vec::new(),
        };
        for m in models {
            let mesh = m.mesh;
            let base = out.positions.len() as u32;
            let positions: Vec<[f32; 3]> = mesh
                .positions
                .chunks_exact(3)
                .map(|p| [p[0], p[1], p[2]])
                .collect();
            let triangles: Vec<[u32; 3]> = mesh
                .indices
                .chunks_exact(3)
                .map(|t| [t[0], t[1], t[2]])
                .collect();
            if let Some(bad) = triangles
                .iter()
                .flatten()
                .find(|&&i| i as usize >= positions.len())
            {
                return Err(ViewerError::invalid(
                    name,
                    format!("{}.f", m.name),
                    bad + 1,
                    "a face names a vertex that does not exist",
                ));
            }
            let normals = if mesh.normals.len() == mesh.positions.len() {
                mesh.normals
                    .chunks_exact(3)
                    .map(|n| [n[0], n[1], n[2]])
                    .collect()
            } else {
                vertex_normals(&positions, &triangles)
            };
            out.positions.extend(positions);
            out.normals.extend(normals);
            out.triangles.extend(
                triangles
                    .iter()
                    .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
            );
        }
        Ok(out)
    }
}

/// Area-weighted average of the faces' normals at each vertex (unit; +z where none).
fn vertex_normals(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut acc = vec![[0.0f64; 3]; positions.len()];
    for t in triangles {
        let p = |i: u32| positions[i as usize].map(f64::from);
        let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        // The cross product's length is twice the area: the weighting comes for free.
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        for &i in t {
            for k in 0..3 {
                acc[i as usize][k] += n[k];
            }
        }
    }
    acc.iter()
        .map(|n| {
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if len > 0.0 {
                [
                    (n[0] / len) as f32,
                    (n[1] / len) as f32,
                    (n[2] / len) as f32,
                ]
            } else {
                [0.0, 0.0, 1.0]
            }
        })
        .collect()
}

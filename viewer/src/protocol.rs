//! The meshcat wire protocol: commands as msgpack maps, objects as three.js JSON.
//!
//! One command is one msgpack map with string keys (one websocket binary frame, or one
//! entry of a static HTML file). Typed arrays travel as msgpack extension types, little
//! endian: 0x12 `Uint8Array`, 0x15 `Int32Array`, 0x16 `Uint32Array`, 0x17
//! `Float32Array`, as meshcat-python's `pack_numpy_array` writes them. Paths are
//! `/`-separated; a `set_object` lands at `path + "/<object>"`, so transforms set on
//! `path` move it. Lengths are metres, angles radians, matrices column-major 4×4.
//!
//! ```
//! use ambient_viewer::protocol::{Command, Geometry, Material, SceneObject};
//! let cmd = Command::set_object(
//!     "/scene/box",
//!     SceneObject::mesh(Geometry::box_([1.0, 2.0, 3.0]), Material::phong(0xff0000, 1.0)),
//! );
//! let bytes = cmd.encode().unwrap();
//! assert_eq!(bytes[0] & 0xf0, 0x80); // a msgpack map
//! ```

use nalgebra::{Isometry3, Matrix4};
use serde::Serialize;
use sha2::{Digest, Sha256};

/// The three.js JSON object format version meshcat's loader expects.
pub const THREE_JSON_VERSION: f64 = 4.5;
/// Sphere tessellation, as meshcat-python's `Sphere` (20 × 20).
pub const SPHERE_SEGMENTS: u32 = 20;
/// Cylinder tessellation, as meshcat-python's `Cylinder` default.
pub const CYLINDER_SEGMENTS: u32 = 50;
/// three.js `DoubleSide`: faces drawn from both sides (meshcat-python's default).
pub const DOUBLE_SIDE: u32 = 2;

/// A msgpack extension value: a typed array for the browser.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename = "_ExtStruct")]
pub struct Ext((i8, serde_bytes::ByteBuf));

/// A three.js buffer attribute (meshcat's packed array).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TypedArray {
    #[serde(rename = "itemSize")]
    pub item_size: u32,
    #[serde(rename = "type")]
    pub kind: &'static str,
    pub array: Ext,
    pub normalized: bool,
}

impl TypedArray {
    /// `Float32Array` of `values` grouped `item_size` per vertex (x, y, z, x, y, z, …).
    pub fn f32(values: &[f32], item_size: u32) -> Self {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        Self {
            item_size,
            kind: "Float32Array",
            array: Ext((0x17, serde_bytes::ByteBuf::from(bytes))),
            normalized: false,
        }
    }

    /// `Uint32Array` (triangle indices).
    pub fn u32(values: &[u32], item_size: u32) -> Self {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        Self {
            item_size,
            kind: "Uint32Array",
            array: Ext((0x16, serde_bytes::ByteBuf::from(bytes))),
            normalized: false,
        }
    }
}

/// Vertex attributes of a `BufferGeometry`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Attributes {
    pub position: TypedArray,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normal: Option<TypedArray>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub color: Option<TypedArray>,
}

/// The `data` of a `BufferGeometry`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BufferData {
    pub attributes: Attributes,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub index: Option<TypedArray>,
}

/// A three.js geometry (its `uuid` is filled in by [`SceneObject`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type")]
pub enum Geometry {
    /// A box centred on the origin; `width`, `height`, `depth` along x, y, z (m).
    BoxGeometry {
        uuid: String,
        width: f64,
        height: f64,
        depth: f64,
    },
    /// A ball centred on the origin (m).
    SphereGeometry {
        uuid: String,
        radius: f64,
        #[serde(rename = "widthSegments")]
        width_segments: u32,
        #[serde(rename = "heightSegments")]
        height_segments: u32,
    },
    /// A cylinder centred on the origin with its axis along **+y** (three.js), m.
    CylinderGeometry {
        uuid: String,
        #[serde(rename = "radiusTop")]
        radius_top: f64,
        #[serde(rename = "radiusBottom")]
        radius_bottom: f64,
        height: f64,
        #[serde(rename = "radialSegments")]
        radial_segments: u32,
    },
    /// Vertices (and optional colours and triangle indices) as typed arrays.
    BufferGeometry { uuid: String, data: BufferData },
    /// A mesh file sent inline, parsed by the browser (`obj` or `dae` text).
    #[serde(rename = "_meshfile_geometry")]
    MeshFile {
        uuid: String,
        format: &'static str,
        data: String,
    },
}

impl Geometry {
    /// A box of full side lengths `size` (m) along x, y, z.
    pub fn box_(size: [f64; 3]) -> Self {
        Geometry::BoxGeometry {
            uuid: String::new(),
            width: size[0],
            height: size[1],
            depth: size[2],
        }
    }

    /// A ball of `radius` (m).
    pub fn sphere(radius: f64) -> Self {
        Geometry::SphereGeometry {
            uuid: String::new(),
            radius,
            width_segments: SPHERE_SEGMENTS,
            height_segments: SPHERE_SEGMENTS,
        }
    }

    /// A cylinder of `radius` and `height` (m) along the object's **y** axis (three.js);
    /// [`SceneObject::with_matrix`] turns it onto z.
    pub fn cylinder(radius: f64, height: f64) -> Self {
        Geometry::CylinderGeometry {
            uuid: String::new(),
            radius_top: radius,
            radius_bottom: radius,
            height,
            radial_segments: CYLINDER_SEGMENTS,
        }
    }

    /// Points (for lines and point clouds) with optional per-vertex RGB in [0, 1].
    pub fn points(positions: &[[f32; 3]], colors: Option<&[[f32; 3]]>) -> Self {
        let flat = |v: &[[f32; 3]]| v.iter().flatten().copied().collect::<Vec<f32>>();
        Geometry::BufferGeometry {
            uuid: String::new(),
            data: BufferData {
                attributes: Attributes {
                    position: TypedArray::f32(&flat(positions), 3),
                    normal: None,
                    color: colors.map(|c| TypedArray::f32(&flat(c), 3)),
                },
                index: None,
            },
        }
    }

    /// An indexed triangle mesh: positions, normals and triangles (meshcat-python's
    /// `TriangularMeshGeometry` layout, plus normals for shading).
    pub fn triangles(mesh: &crate::mesh::TriangleMesh) -> Self {
        let flat = |v: &[[f32; 3]]| v.iter().flatten().copied().collect::<Vec<f32>>();
        let index: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
        Geometry::BufferGeometry {
            uuid: String::new(),
            data: BufferData {
                attributes: Attributes {
                    position: TypedArray::f32(&flat(&mesh.positions), 3),
                    normal: Some(TypedArray::f32(&flat(&mesh.normals), 3)),
                    color: None,
                },
                index: Some(TypedArray::u32(&index, 3)),
            },
        }
    }

    /// An OBJ file's text, parsed in the browser (all its parts must have the same
    /// attributes: meshcat merges them).
    pub fn obj(text: &str) -> Self {
        Geometry::MeshFile {
            uuid: String::new(),
            format: "obj",
            data: text.to_string(),
        }
    }

    fn set_uuid(&mut self, id: String) {
        match self {
            Geometry::BoxGeometry { uuid, .. }
            | Geometry::SphereGeometry { uuid, .. }
            | Geometry::CylinderGeometry { uuid, .. }
            | Geometry::BufferGeometry { uuid, .. }
            | Geometry::MeshFile { uuid, .. } => *uuid = id,
        }
    }
}

/// A three.js material.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Material {
    /// `MeshPhongMaterial`, `MeshLambertMaterial`, `MeshBasicMaterial` or
    /// `LineBasicMaterial`, with meshcat-python's `GenericMaterial` fields.
    Generic(GenericMaterial),
    /// `PointsMaterial`: points of `size` (m).
    Points {
        uuid: String,
        #[serde(rename = "type")]
        kind: &'static str,
        color: u32,
        size: f64,
        #[serde(rename = "vertexColors")]
        vertex_colors: u32,
    },
}

/// The fields meshcat-python's `GenericMaterial.lower` writes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GenericMaterial {
    pub uuid: String,
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// 0xRRGGBB.
    pub color: u32,
    pub reflectivity: f64,
    pub side: u32,
    pub transparent: bool,
    pub opacity: f64,
    pub linewidth: f64,
    pub wireframe: bool,
    #[serde(rename = "wireframeLinewidth")]
    pub wireframe_linewidth: f64,
    /// three.js enum: 0 none, 2 per vertex.
    #[serde(rename = "vertexColors")]
    pub vertex_colors: u32,
}

impl Material {
    fn generic(kind: &'static str, color: u32, opacity: f64) -> Self {
        Material::Generic(GenericMaterial {
            uuid: String::new(),
            kind,
            color,
            reflectivity: 0.5,
            side: DOUBLE_SIDE,
            // As meshcat-python: transparent exactly when the opacity is below one.
            transparent: opacity != 1.0,
            opacity,
            linewidth: 1.0,
            wireframe: false,
            wireframe_linewidth: 1.0,
            vertex_colors: 0,
        })
    }

    /// A shaded surface of colour 0xRRGGBB and `opacity` in [0, 1].
    pub fn phong(color: u32, opacity: f64) -> Self {
        Self::generic("MeshPhongMaterial", color, opacity)
    }

    /// A line material (browsers draw lines one pixel wide whatever `linewidth` says).
    pub fn line(color: u32) -> Self {
        Self::generic("LineBasicMaterial", color, 1.0)
    }

    /// A line coloured per vertex.
    pub fn line_vertex_colors() -> Self {
        let mut m = Self::generic("LineBasicMaterial", 0xffffff, 1.0);
        if let Material::Generic(g) = &mut m {
            g.vertex_colors = 2;
        }
        m
    }

    /// Points of `size` (m), coloured per vertex.
    pub fn points(size: f64) -> Self {
        Material::Points {
            uuid: String::new(),
            kind: "PointsMaterial",
            color: 0xffffff,
            size,
            vertex_colors: 2,
        }
    }

    fn set_uuid(&mut self, id: String) {
        match self {
            Material::Generic(g) => g.uuid = id,
            Material::Points { uuid, .. } => *uuid = id,
        }
    }
}

/// How three.js draws an object's geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ObjectKind {
    /// Triangles.
    Mesh,
    /// A polyline through the vertices.
    Line,
    /// Separate segments between vertex pairs.
    LineSegments,
    /// A point cloud.
    Points,
}

/// The `object` entry of a three.js JSON scene object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectNode {
    pub uuid: String,
    #[serde(rename = "type")]
    pub kind: ObjectKind,
    pub geometry: String,
    pub material: String,
    /// The geometry's pose in the object frame, column-major 4×4.
    pub matrix: [f64; 16],
}

/// `metadata` of a three.js JSON object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metadata {
    pub version: f64,
    #[serde(rename = "type")]
    pub kind: &'static str,
}

/// One drawable: a geometry with a material, as three.js JSON.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneObject {
    pub metadata: Metadata,
    pub geometries: Vec<Geometry>,
    pub materials: Vec<Material>,
    pub object: ObjectNode,
}

impl SceneObject {
    /// An object of `kind` drawing `geometry` with `material` at the identity pose.
    pub fn new(kind: ObjectKind, mut geometry: Geometry, mut material: Material) -> Self {
        // Deterministic ids (the same scene gives the same bytes), distinct per object.
        let body = format!("{kind:?}{geometry:?}{material:?}");
        let (g, m, o) = (uuid(&body, "g"), uuid(&body, "m"), uuid(&body, "o"));
        geometry.set_uuid(g.clone());
        material.set_uuid(m.clone());
        Self {
            metadata: Metadata {
                version: THREE_JSON_VERSION,
                kind: "Object",
            },
            geometries: vec![geometry],
            materials: vec![material],
            object: ObjectNode {
                uuid: o,
                kind,
                geometry: g,
                material: m,
                matrix: column_major(&Matrix4::identity()),
            },
        }
    }

    /// A triangle mesh.
    pub fn mesh(geometry: Geometry, material: Material) -> Self {
        Self::new(ObjectKind::Mesh, geometry, material)
    }

    /// The same object with its geometry posed by `matrix` in the object frame.
    pub fn with_matrix(mut self, matrix: &Matrix4<f64>) -> Self {
        self.object.matrix = column_major(matrix);
        self
    }
}

/// A `set_property` value.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PropertyValue {
    Bool(bool),
    Number(f64),
    Vector(Vec<f64>),
    Text(String),
}

/// One keyframe of an animation track: `time` in frames, `value` a vector or quaternion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Key {
    pub time: f64,
    pub value: Vec<f64>,
}

/// A track of keyframes for one property (`.position` vector3, `.quaternion`
/// quaternion [x, y, z, w]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Track {
    pub name: String,
    #[serde(rename = "type")]
    pub kind: &'static str,
    pub keys: Vec<Key>,
}

/// The tracks of one path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Clip {
    /// Frames per second: key times are frames, the viewer divides them by this.
    pub fps: f64,
    pub name: String,
    pub tracks: Vec<Track>,
}

/// A clip bound to the path it moves.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathClip {
    pub path: String,
    pub clip: Clip,
}

/// Playback options of `set_animation`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AnimationOptions {
    pub play: bool,
    pub repetitions: u32,
}

/// One meshcat command.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Command {
    /// Draws `object` at `path + "/<object>"`, replacing what was there.
    SetObject { path: String, object: SceneObject },
    /// Poses the frame `path` in its parent (column-major 4×4).
    SetTransform { path: String, matrix: [f64; 16] },
    /// Sets a property (`visible`, `color`, `position`, …) of `path`.
    SetProperty {
        path: String,
        property: String,
        value: PropertyValue,
    },
    /// Removes `path` and everything under it.
    Delete { path: String },
    /// Replaces the animation (the `path` field is always empty, as meshcat-python's).
    SetAnimation {
        path: String,
        animations: Vec<PathClip>,
        options: AnimationOptions,
    },
}

impl Command {
    /// `set_object` at `path` (the object's ids are made distinct per path).
    pub fn set_object(path: &str, mut object: SceneObject) -> Self {
        let (g, m, o) = (
            uuid(&object.object.geometry, path),
            uuid(&object.object.material, path),
            uuid(&object.object.uuid, path),
        );
        for geometry in &mut object.geometries {
            geometry.set_uuid(g.clone());
        }
        for material in &mut object.materials {
            material.set_uuid(m.clone());
        }
        object.object.geometry = g;
        object.object.material = m;
        object.object.uuid = o;
        Command::SetObject {
            path: path.to_string(),
            object,
        }
    }

    /// `set_transform` of `path` to `pose`.
    pub fn set_transform(path: &str, pose: &Isometry3<f64>) -> Self {
        Command::SetTransform {
            path: path.to_string(),
            matrix: column_major(&pose.to_homogeneous()),
        }
    }

    /// `set_property`.
    pub fn set_property(path: &str, property: &str, value: PropertyValue) -> Self {
        Command::SetProperty {
            path: path.to_string(),
            property: property.to_string(),
            value,
        }
    }

    /// `delete`.
    pub fn delete(path: &str) -> Self {
        Command::Delete {
            path: path.to_string(),
        }
    }

    /// `set_animation` of `animations`, played once (or `repetitions` times).
    pub fn set_animation(animations: Vec<PathClip>, play: bool, repetitions: u32) -> Self {
        Command::SetAnimation {
            path: String::new(),
            animations,
            options: AnimationOptions { play, repetitions },
        }
    }

    /// The command's msgpack bytes (a map with string keys).
    pub fn encode(&self) -> Result<Vec<u8>, rmp_serde::encode::Error> {
        rmp_serde::to_vec_named(self)
    }
}

/// A 4×4 matrix as 16 numbers in column-major order (three.js `Matrix4.fromArray`).
pub fn column_major(m: &Matrix4<f64>) -> [f64; 16] {
    let mut out = [0.0; 16];
    // nalgebra stores column-major already.
    out.copy_from_slice(m.as_slice());
    out
}

/// A deterministic RFC 4122-shaped id from `body` and a role tag.
fn uuid(body: &str, role: &str) -> String {
    let d = Sha256::new()
        .chain_update(role.as_bytes())
        .chain_update(body.as_bytes())
        .finalize();
    let h: String = d.iter().take(16).map(|b| format!("{b:02x}")).collect();
    format!(
        "{}-{}-{}-{}-{}",
        &h[0..8],
        &h[8..12],
        &h[12..16],
        &h[16..20],
        &h[20..32]
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typed_arrays_are_little_endian_ext_0x17() {
        let cmd = Command::set_object(
            "/a",
            SceneObject::new(
                ObjectKind::Line,
                Geometry::points(&[[1.0, 0.0, 0.0]], None),
                Material::line(0),
            ),
        );
        let bytes = cmd.encode().unwrap();
        // ext 8 (0xc7) of 12 bytes, type 0x17, then 1.0f32 little endian.
        let needle = [0xc7, 12, 0x17, 0x00, 0x00, 0x80, 0x3f];
        assert!(bytes.windows(needle.len()).any(|w| w == needle));
    }

    #[test]
    fn objects_of_different_content_get_different_ids() {
        let a = SceneObject::mesh(Geometry::sphere(1.0), Material::phong(0, 1.0));
        let b = SceneObject::mesh(Geometry::sphere(2.0), Material::phong(0, 1.0));
        assert_ne!(a.object.uuid, b.object.uuid);
        assert_eq!(a.object.geometry, uuid_of(&a.geometries[0]));
    }

    fn uuid_of(g: &Geometry) -> String {
        match g {
            Geometry::SphereGeometry { uuid, .. } => uuid.clone(),
            _ => unreachable!(),
        }
    }
}

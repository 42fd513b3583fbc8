//! The maze scene and its collision, distance and penetration queries for a point robot.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::Path;

use crate::aabb::Aabb;
use crate::decomposition::free_space_boxes;
use crate::error::SceneError;
use crate::generator::{Grid, MazeConfig};

/// Identifies the scene format in every scene file.
pub const SCENE_FORMAT: &str = "ambient-scene/maze2d";
/// Version of the scene file format described in `docs/FORMATS.md`.
pub const SCENE_FORMAT_VERSION: u32 = 1;

/// Rectangular workspace bounds (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds2 {
    pub lower: [f64; 2],
    pub upper: [f64; 2],
}

/// The serialised form of a maze: exactly what a scene file holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MazeSpec {
    pub format: String,
    pub version: u32,
    pub name: String,
    /// The generator parameters that produced this maze, if it was generated.
    pub generator: Option<MazeConfig>,
    pub bounds: Bounds2,
    /// Obstacle padding (m): each wall grown by this much along each axis.
    pub padding: f64,
    /// Unpadded wall boxes.
    pub walls: Vec<Aabb>,
    /// Overlapping boxes whose union is the padded free space.
    pub free_boxes: Vec<Aabb>,
}

/// A 2-D maze: walls, padding, bounds and the free-space decomposition.
///
/// ```
/// use ambient_scenes::Maze;
/// let maze = Maze::default_maze();
/// assert_eq!(maze.bounds().upper, [5.0, 5.0]);
/// assert!(maze.segment_is_free([0.5, 0.5], [0.5, 0.6]));
/// ```
#[derive(Debug, Clone)]
pub struct Maze {
    spec: MazeSpec,
    padded: Vec<Aabb>,
    hash: String,
}

impl Maze {
    /// The paper's default maze (generator seed 0), also shipped as
    /// `scenes/assets/maze-seed0.json`.
    pub fn default_maze() -> Self {
        Self::generate(&MazeConfig::default()).expect("default maze config is valid")
    }

    /// Generates the maze described by `cfg`.
    pub fn generate(cfg: &MazeConfig) -> Result<Self, SceneError> {
        cfg.validate()
            .map_err(|(field, value, reason)| SceneError::Invalid {
                path: "<maze config>".into(),
                field: format!("generator.{field}"),
                value,
                reason,
            })?;
        let grid = Grid::generate(cfg);
        let spec = MazeSpec {
            format: SCENE_FORMAT.to_string(),
            version: SCENE_FORMAT_VERSION,
            name: format!("maze-{}x{}-seed{}", cfg.cols, cfg.rows, cfg.seed),
            generator: Some(cfg.clone()),
            bounds: Bounds2 {
                lower: [0.0, 0.0],
                upper: [
                    cfg.cols as f64 * cfg.cell_size,
                    cfg.rows as f64 * cfg.cell_size,
                ],
            },
            padding: cfg.padding,
            walls: grid.walls(cfg),
            free_boxes: free_space_boxes(&grid, cfg),
        };
        Self::from_spec(spec, Path::new("<generated>"))
    }

    /// Builds a maze from its serialised form, checking every field; `path` names the
    /// source in errors.
    pub fn from_spec(spec: MazeSpec, path: &Path) -> Result<Self, SceneError> {
        let bad = |field: String, value: String, reason: &str| SceneError::Invalid {
            path: path.to_path_buf(),
            field,
            value,
            reason: reason.to_string(),
        };
        if spec.format != SCENE_FORMAT {
            return Err(bad(
                "format".into(),
                format!("{:?}", spec.format),
                &format!("expected {SCENE_FORMAT:?}"),
            ));
        }
        if spec.version != SCENE_FORMAT_VERSION {
            return Err(bad(
                "version".into(),
                spec.version.to_string(),
                &format!("this build reads version {SCENE_FORMAT_VERSION}"),
            ));
        }
        let b = spec.bounds;
        for i in 0..2 {
            if !(b.lower[i].is_finite() && b.upper[i].is_finite() && b.lower[i] < b.upper[i]) {
                return Err(bad(
                    "bounds".into(),
                    format!("{:?}..{:?}", b.lower, b.upper),
                    "need finite lower < upper on both axes",
                ));
            }
        }
        if !(spec.padding.is_finite() && spec.padding >= 0.0) {
            return Err(bad(
                "padding".into(),
                spec.padding.to_string(),
                "must be finite and >= 0",
            ));
        }
        for (list, boxes) in [("walls", &spec.walls), ("free_boxes", &spec.free_boxes)] {
            for (k, bx) in boxes.iter().enumerate() {
                let ok = bx.center.iter().all(|v| v.is_finite())
                    && bx.half_extents.iter().all(|v| v.is_finite() && *v > 0.0);
                if !ok {
                    return Err(bad(
                        format!("{list}[{k}]"),
                        format!("{bx:?}"),
                        "centre must be finite and half_extents > 0",
                    ));
                }
            }
        }
        let padded = spec
            .walls
            .iter()
            .map(|w| w.inflated(spec.padding))
            .collect();
        let hash = content_hash(&spec);
        Ok(Self { spec, padded, hash })
    }

    /// The serialised form.
    pub fn spec(&self) -> &MazeSpec {
        &self.spec
    }

    /// Scene name, e.g. `maze-5x5-seed0`.
    pub fn name(&self) -> &str {
        &self.spec.name
    }

    /// `sha256:<hex>` of the canonical JSON of the scene; datasets record it.
    pub fn content_hash(&self) -> &str {
        &self.hash
    }

    /// Workspace bounds (m).
    pub fn bounds(&self) -> Bounds2 {
        self.spec.bounds
    }

    /// Obstacle padding (m).
    pub fn padding(&self) -> f64 {
        self.spec.padding
    }

    /// Unpadded walls.
    pub fn walls(&self) -> &[Aabb] {
        &self.spec.walls
    }

    /// Walls grown by the padding.
    pub fn padded_walls(&self) -> &[Aabb] {
        &self.padded
    }

    /// Overlapping boxes whose union is the padded free space.
    pub fn free_boxes(&self) -> &[Aabb] {
        &self.spec.free_boxes
    }

    /// True when `p` lies in the closed bounds.
    #[inline]
    pub fn in_bounds(&self, p: [f64; 2]) -> bool {
        let b = &self.spec.bounds;
        p[0] >= b.lower[0] && p[0] <= b.upper[0] && p[1] >= b.lower[1] && p[1] <= b.upper[1]
    }

    /// True when `p` is in bounds and outside every padded wall (on its boundary counts
    /// as free).
    #[inline]
    pub fn is_free(&self, p: [f64; 2]) -> bool {
        self.in_bounds(p) && !self.padded.iter().any(|w| w.contains_interior(p))
    }

    /// [`Maze::is_free`] with the padding grown by a further `extra` metres (L∞).
    #[inline]
    pub fn is_free_with_margin(&self, p: [f64; 2], extra: f64) -> bool {
        self.in_bounds(p)
            && !self
                .padded
                .iter()
                .any(|w| w.inflated(extra).contains_interior(p))
    }

    /// Euclidean signed distance (m) from `p` to the nearest unpadded wall: positive in
    /// free space, minus the penetration depth inside a wall.
    pub fn signed_distance(&self, p: [f64; 2]) -> f64 {
        min_signed_distance(&self.spec.walls, p)
    }

    /// Euclidean signed distance (m) from `p` to the nearest padded wall.
    pub fn signed_distance_padded(&self, p: [f64; 2]) -> f64 {
        min_signed_distance(&self.padded, p)
    }

    /// Penetration depth (m) of `p` into the unpadded walls; 0 in free space.
    pub fn penetration(&self, p: [f64; 2]) -> f64 {
        (-self.signed_distance(p)).max(0.0)
    }

    /// Penetration depth (m) of `p` into the padded walls; 0 in padded free space.
    pub fn penetration_padded(&self, p: [f64; 2]) -> f64 {
        (-self.signed_distance_padded(p)).max(0.0)
    }

    /// Exact check that the straight segment `a`–`b` stays in bounds and never enters
    /// a padded wall's interior (no sampling).
    #[inline]
    pub fn segment_is_free(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        self.in_bounds(a)
            && self.in_bounds(b)
            && !self.padded.iter().any(|w| w.segment_hits_interior(a, b))
    }

    /// Exact segment check against the unpadded walls (for evaluation).
    pub fn segment_is_free_unpadded(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        !self
            .spec
            .walls
            .iter()
            .any(|w| w.segment_hits_interior(a, b))
    }

    /// Euclidean distance (m) from `p` to the bounds; 0 inside them.
    pub fn out_of_bounds_distance(&self, p: [f64; 2]) -> f64 {
        let b = &self.spec.bounds;
        let dx = (b.lower[0] - p[0]).max(p[0] - b.upper[0]).max(0.0);
        let dy = (b.lower[1] - p[1]).max(p[1] - b.upper[1]).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }

    /// How far (m) `p` is inside an unpadded wall or outside the bounds; 0 when it is
    /// in free space. This is the penetration evaluation thresholds.
    pub fn violation(&self, p: [f64; 2]) -> f64 {
        self.penetration(p).max(self.out_of_bounds_distance(p))
    }

    /// The largest [`Maze::violation`] (m) of any point of the segment `a`–`b`, exactly.
    ///
    /// Per wall the depth along a segment is concave ([`Aabb::segment_max_depth`]); the
    /// distance outside the (convex) bounds is convex, so its maximum is at an end.
    pub fn segment_max_violation(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        self.spec
            .walls
            .iter()
            .map(|w| w.segment_max_depth(a, b))
            .fold(0.0, f64::max)
            .max(self.out_of_bounds_distance(a))
            .max(self.out_of_bounds_distance(b))
    }

    /// Area of the padded free space (m²), from a fine grid count; used to sanity-check
    /// decompositions.
    pub fn free_area_estimate(&self, n: usize) -> f64 {
        let b = self.spec.bounds;
        let (w, h) = (b.upper[0] - b.lower[0], b.upper[1] - b.lower[1]);
        let mut free = 0usize;
        for iy in 0..n {
            for ix in 0..n {
                let p = [
                    b.lower[0] + (ix as f64 + 0.5) * w / n as f64,
                    b.lower[1] + (iy as f64 + 0.5) * h / n as f64,
                ];
                free += self.is_free(p) as usize;
            }
        }
        free as f64 / (n * n) as f64 * w * h
    }
}

fn min_signed_distance(boxes: &[Aabb], p: [f64; 2]) -> f64 {
    boxes
        .iter()
        .map(|b| b.signed_distance(p))
        .fold(f64::INFINITY, f64::min)
}

fn content_hash(spec: &MazeSpec) -> String {
    let bytes = serde_json::to_vec(spec).expect("maze spec serialises");
    let digest = Sha256::digest(&bytes);
    format!("sha256:{}", hex(&digest))
}

/// Lower-case hex of `bytes`.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

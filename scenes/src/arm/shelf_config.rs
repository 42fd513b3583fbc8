//! The ranges the procedural shelf scene generator ([`super::shelf`]) samples from, kept
//! apart from the generator so a scene can record the settings it was made with
//! without depending on the generator.

use serde::{Deserialize, Serialize};

/// A closed range `[min, max]` of a sampled parameter.
pub type Range = [f64; 2];

/// Ranges of the shelf scene generator (metres, radians). The table's top is the plane
/// z = 0 of the robot base frame; azimuths are measured about +z from the robot's +x.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShelfConfig {
    pub seed: u64,
    /// Horizontal distance from the base to the shelf's open front (m).
    pub shelf_distance: Range,
    /// Azimuth of the shelf's centre (rad).
    pub shelf_azimuth: Range,
    /// Extra yaw of the shelf about its own vertical axis (rad).
    pub shelf_yaw: Range,
    /// Cavity rows.
    pub levels: [usize; 2],
    /// Cavity columns.
    pub columns: [usize; 2],
    /// Clear height of each cavity (m).
    pub level_height: Range,
    /// Clear width of each cavity (m).
    pub column_width: Range,
    /// Shelf depth, front to back (m).
    pub depth: Range,
    /// Thickness of boards and walls (m).
    pub board_thickness: Range,
    /// Height of the lowest board above the table (m).
    pub base_height: Range,
    /// Number of open bins.
    pub bins: [usize; 2],
    /// Horizontal distance from the base to a bin's centre (m).
    pub bin_distance: Range,
    /// Angle between the shelf's azimuth and a bin's (rad); bins go left and right.
    pub bin_offset_azimuth: Range,
    /// Bin outer width and depth (m).
    pub bin_size: Range,
    /// Bin wall height (m).
    pub bin_height: Range,
    /// Bin wall thickness (m).
    pub bin_wall: Range,
    /// Number of objects.
    pub objects: [usize; 2],
    /// Half extents of box objects (m).
    pub box_half_extent: Range,
    /// Radius of cylinder objects (m).
    pub cylinder_radius: Range,
    /// Height of cylinder objects (m).
    pub cylinder_height: Range,
    /// Table half extents in x and y (m) and thickness; the table starts `table_gap`
    /// in front of the base so the base sits beside it.
    pub table_half_extents: [f64; 2],
    pub table_thickness: f64,
    pub table_gap: f64,
    /// Clearance recorded in the scene for start/goal sampling (m).
    pub clearance: f64,
    /// Scenes sampled before giving up.
    pub max_attempts: usize,
    /// IK targets tried per class when validating a scene.
    pub validation_targets: usize,
}

impl Default for ShelfConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            shelf_distance: [0.5, 0.7],
            shelf_azimuth: [-0.4, 0.4],
            shelf_yaw: [-0.15, 0.15],
            levels: [2, 4],
            columns: [1, 3],
            level_height: [0.2, 0.3],
            column_width: [0.25, 0.35],
            depth: [0.25, 0.35],
            board_thickness: [0.015, 0.03],
            base_height: [0.0, 0.2],
            bins: [1, 2],
            bin_distance: [0.45, 0.6],
            bin_offset_azimuth: [0.9, 1.3],
            bin_size: [0.22, 0.32],
            bin_height: [0.08, 0.16],
            bin_wall: [0.008, 0.015],
            objects: [3, 10],
            box_half_extent: [0.015, 0.04],
            cylinder_radius: [0.015, 0.035],
            cylinder_height: [0.05, 0.14],
            table_half_extents: [0.6, 0.9],
            table_thickness: 0.05,
            table_gap: 0.12,
            clearance: 0.01,
            max_attempts: 200,
            validation_targets: 20,
        }
    }
}

impl ShelfConfig {
    /// The first field whose range is empty, reversed or not finite.
    pub fn validate(&self) -> Result<(), (String, String, String)> {
        let ranges: [(&str, &Range); 18] = [
            ("shelf_distance", &self.shelf_distance),
            ("shelf_azimuth", &self.shelf_azimuth),
            ("shelf_yaw", &self.shelf_yaw),
            ("level_height", &self.level_height),
            ("column_width", &self.column_width),
            ("depth", &self.depth),
            ("board_thickness", &self.board_thickness),
            ("base_height", &self.base_height),
            ("bin_distance", &self.bin_distance),
            ("bin_offset_azimuth", &self.bin_offset_azimuth),
            ("bin_size", &self.bin_size),
            ("bin_height", &self.bin_height),
            ("bin_wall", &self.bin_wall),
            ("box_half_extent", &self.box_half_extent),
            ("cylinder_radius", &self.cylinder_radius),
            ("cylinder_height", &self.cylinder_height),
            ("table_half_extents", &self.table_half_extents),
            (
                "table_thickness/table_gap",
                &[self.table_thickness, self.table_thickness + self.table_gap],
            ),
        ];
        for (name, r) in ranges {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
                return Err((
                    name.into(),
                    format!("{r:?}"),
                    "needs finite min <= max".into(),
                ));
            }
        }
        for (name, r) in [
            ("levels", self.levels),
            ("columns", self.columns),
            ("objects", self.objects),
            ("bins", self.bins),
        ] {
            if r[0] > r[1] || r[1] > 16 {
                return Err((
                    name.into(),
                    format!("{r:?}"),
                    "needs min <= max <= 16".into(),
                ));
            }
        }
        if self.levels[0] == 0 || self.columns[0] == 0 {
            return Err((
                "levels/columns".into(),
                "0".into(),
                "a shelf has at least one cavity".into(),
            ));
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return Err((
                "clearance".into(),
                self.clearance.to_string(),
                "must be >= 0".into(),
            ));
        }
        if self.max_attempts == 0 || self.validation_targets == 0 {
            return Err((
                "max_attempts/validation_targets".into(),
                "0".into(),
                "must be >= 1".into(),
            ));
        }
        Ok(())
    }
}

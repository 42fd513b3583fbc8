//! Path simplification: vertex reduction and randomized shortcutting (Geraerts &
//! Overmars 2007, "Creating high-quality paths for motion planning"), as OMPL's
//! `PathSimplifier` runs them. Every motion of the result passes the space's motion
//! validator, and the result is never longer than the input.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::problem::Path;
use crate::space::{cumulative_lengths, distance, segment_at};
use crate::space_information::SpaceInformation;

/// Simplifier parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimplifyConfig {
    /// Greedy vertex reduction before and after shortcutting: from each vertex, the
    /// farthest later vertex reachable by one valid motion replaces everything between.
    /// At most `n²/2` motion checks on `n` vertices, usually far fewer; most of the
    /// shortening on raw RRTConnect paths.
    pub reduce_vertices: bool,
    /// Random shortcut attempts: two random points on the path (by arc length, on
    /// different segments) joined when the motion between them is valid. Each attempt
    /// costs one motion check as long as the shortcut.
    pub shortcut_attempts: usize,
    /// Stop shortcutting after this many attempts in a row fail to shorten the path.
    pub max_failures_in_row: usize,
}

impl Default for SimplifyConfig {
    fn default() -> Self {
        Self {
            reduce_vertices: true,
            shortcut_attempts: 30,
            max_failures_in_row: 8,
        }
    }
}

/// What [`simplify`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SimplifyStats {
    /// Motion checks made, the final re-validation included.
    pub motion_checks: usize,
    /// Shortcuts accepted.
    pub shortcuts: usize,
    /// Input and output lengths (m or rad).
    pub length_before: f64,
    pub length_after: f64,
}

/// Simplifies `path` (whose motions must be valid): vertex reduction, random
/// shortcuts seeded by `rng`, vertex reduction again. The endpoints are kept exactly.
/// Every motion of the result is re-validated at the end (each new motion and the
/// stubs of the segments it cuts were validated when made, so this is a safety net);
/// should one fail, the input is returned unchanged.
///
/// ```
/// use ambient_planners::prelude::*;
/// use ambient_planners::shortcut::{simplify, SimplifyConfig};
/// use ambient_scenes::Maze;
/// use rand::SeedableRng;
///
/// let maze = Maze::default_maze();
/// let checker = MazeValidity::new(&maze);
/// let si = SpaceInformation::new(BoxSpace::new([0.0; 2], [5.0; 2]), &checker, &checker);
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
/// let raw = Rrt::new(RrtConfig::default())
///     .solve(&si, [0.5, 0.5], [4.5, 4.5], &Termination::default(), &mut rng)?;
/// let (short, stats) = simplify(&si, &raw, &SimplifyConfig::default(), &mut rng);
/// assert!(short.length() <= raw.length());
/// assert!(short.states.windows(2).all(|w| maze.segment_is_free(w[0], w[1])));
/// # Ok::<(), PlanError>(())
/// ```
pub fn simplify<const D: usize>(
    si: &SpaceInformation<'_, D>,
    path: &Path<D>,
    config: &SimplifyConfig,
    rng: &mut ChaCha8Rng,
) -> (Path<D>, SimplifyStats) {
    let mut stats = SimplifyStats {
        length_before: path.length(),
        ..Default::default()
    };
    let mut states = path.states.clone();
    if config.reduce_vertices {
        states = reduce_vertices(si, &states, &mut stats);
    }
    shortcut(si, &mut states, config, rng, &mut stats);
    if config.reduce_vertices {
        states = reduce_vertices(si, &states, &mut stats);
    }
    let mut all_valid = true;
    for w in states.windows(2) {
        stats.motion_checks += 1;
        if !si.motion.check_motion(&w[0], &w[1]) {
            all_valid = false;
            break;
        }
    }
    let out = Path { states };
    if !all_valid || out.length() > stats.length_before {
        tracing::warn!("simplification failed its re-validation; keeping the input path");
        stats.length_after = stats.length_before;
        return (path.clone(), stats);
    }
    stats.length_after = out.length();
    (out, stats)
}

/// Greedy vertex reduction: from each kept vertex, jump to the farthest later vertex
/// joined to it by a valid motion.
fn reduce_vertices<const D: usize>(
    si: &SpaceInformation<'_, D>,
    states: &[[f64; D]],
    stats: &mut SimplifyStats,
) -> Vec<[f64; D]> {
    let n = states.len();
    if n <= 2 {
        return states.to_vec();
    }
    let mut out = vec![states[0]];
    let mut i = 0;
    while i + 1 < n {
        // The next vertex is always reachable (the input's motions are valid).
        let mut next = i + 1;
        for j in (i + 2..n).rev() {
            stats.motion_checks += 1;
            if si.motion.check_motion(&states[i], &states[j]) {
                next = j;
                break;
            }
        }
        out.push(states[next]);
        i = next;
    }
    out
}

/// Random shortcuts between points on different segments.
fn shortcut<const D: usize>(
    si: &SpaceInformation<'_, D>,
    states: &mut Vec<[f64; D]>,
    config: &SimplifyConfig,
    rng: &mut ChaCha8Rng,
    stats: &mut SimplifyStats,
) {
    let mut failures = 0;
    for _ in 0..config.shortcut_attempts {
        if failures >= config.max_failures_in_row || states.len() < 3 {
            break;
        }
        // Cumulative arc length at each vertex.
        let cum = cumulative_lengths(states);
        let total = cum[cum.len() - 1];
        if total <= 0.0 {
            break;
        }
        let (mut s1, mut s2) = (rng.gen_range(0.0..total), rng.gen_range(0.0..total));
        if s1 > s2 {
            std::mem::swap(&mut s1, &mut s2);
        }
        let (k1, p1) = point_at(states, &cum, s1);
        let (k2, p2) = point_at(states, &cum, s2);
        if k1 == k2 {
            failures += 1;
            continue;
        }
        // The replaced stretch p1 → states[k1 + 1] → … → states[k2] → p2.
        let old =
            distance(&p1, &states[k1 + 1]) + (cum[k2] - cum[k1 + 1]) + distance(&states[k2], &p2);
        let new = distance(&p1, &p2);
        stats.motion_checks += 1;
        // A motion validator takes its first state as valid: p1 was only on a checked
        // segment, so it is checked itself.
        if new >= old || !si.validity.is_valid(&p1) || !si.motion.check_motion(&p1, &p2) {
            failures += 1;
            continue;
        }
        // The stubs left of the cut segments are checked at their own sample points
        // too: a discrete validator's verdict on a segment says nothing exact about
        // its parts.
        let stubs_valid = (p1 == states[k1] || si.motion.check_motion(&states[k1], &p1))
            && (p2 == states[k2 + 1] || si.motion.check_motion(&p2, &states[k2 + 1]));
        stats.motion_checks += 2;
        if !stubs_valid {
            failures += 1;
            continue;
        }
        failures = 0;
        stats.shortcuts += 1;
        let mut next = Vec::with_capacity(states.len());
        next.extend_from_slice(&states[..=k1]);
        if p1 != states[k1] {
            next.push(p1);
        }
        if p2 != states[k2 + 1] {
            next.push(p2);
        }
        next.extend_from_slice(&states[k2 + 1..]);
        *states = next;
    }
}

/// The point at arc length `s` and the index of the segment holding it.
fn point_at<const D: usize>(states: &[[f64; D]], cum: &[f64], s: f64) -> (usize, [f64; D]) {
    let (k, t) = segment_at(cum, s);
    let (a, b) = (&states[k], &states[k + 1]);
    (k, std::array::from_fn(|i| a[i] + t * (b[i] - a[i])))
}

//! RRTConnect / BiRRT (Kuffner & LaValle 2000): two trees, one from the start and one
//! from the goal, each greedily connecting to the other's new states, as OMPL's
//! `RRTConnect`, with VAMP's three options for fast arm planning (a direct first try,
//! tree balancing and dynamic-domain sampling), all off by default.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::time::Instant;

use crate::halton::Halton;
use crate::nearest::Nearest;
use crate::problem::{check_endpoints, Path, PlanError, Planner, Termination};
use crate::rrt::trace;
use crate::space_information::SpaceInformation;

/// RRTConnect parameters. The default is OMPL's planner; [`RrtConnectConfig::arm`] is
/// VAMP's settings for the Panda.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RrtConnectConfig {
    /// Longest edge added per extension (m or rad); 0 means 0.2 × maximum extent.
    /// Longer edges mean fewer nearest-neighbour searches but longer motion checks that
    /// fail more often.
    pub range: f64,
    /// Check the straight start → goal motion before growing any tree, returning it
    /// when free (VAMP does; OMPL does not). Costs one motion check on hard problems and
    /// saves the whole search on easy ones.
    pub direct_first: bool,
    /// Grow the tree with fewer states each iteration (ties alternate) instead of
    /// strictly alternating: keeps a tree trapped in a narrow region from being starved.
    pub balance: bool,
    /// Dynamic-domain sampling; `None` samples the whole space for every extension.
    pub dynamic_domain: Option<DynamicDomain>,
    /// Where the samples the trees grow towards come from. Changes the iterations a
    /// search takes, not their cost: on MotionBenchMaker's cage the plain Halton
    /// sequence takes ~40 % fewer than uniform draws (docs/notebook/benchmark-history.md,
    /// "Why cage was slower"), but a fixed sequence gives a failed search nothing new on
    /// a retry.
    pub sampler: StateSampler,
}

/// The sequence of states an RRTConnect search grows its trees towards.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StateSampler {
    /// Independent uniform draws from the seed's generator (OMPL's default).
    #[default]
    Uniform,
    /// The Halton sequence from its first point, the same on every search whatever
    /// the seed: VAMP's default (`vamp.panda.halton()`, reset per problem).
    Halton,
    /// The Halton sequence shifted by a random offset per joint drawn from the seed
    /// (modulo the box): Halton's even spread, with the seed choosing the sequence.
    HaltonShifted,
}

impl StateSampler {
    /// Every sampler by its command-line name, the default first.
    pub const NAMES: [&'static str; 3] = ["uniform", "halton", "halton-shifted"];

    /// The command-line name (`halton-shifted`; a config file spells it `halton_shifted`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Uniform => Self::NAMES[0],
            Self::Halton => Self::NAMES[1],
            Self::HaltonShifted => Self::NAMES[2],
        }
    }
}

/// A state sampler name that is none of [`StateSampler::NAMES`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("sampler {0:?}: expected uniform, halton or halton-shifted")]
pub struct UnknownSampler(pub String);

/// Parses a command-line name, or the config file's snake_case one.
///
/// ```
/// use ambient_planners::rrt_connect::StateSampler;
/// assert_eq!("halton-shifted".parse(), Ok(StateSampler::HaltonShifted));
/// assert_eq!("halton_shifted".parse(), Ok(StateSampler::HaltonShifted));
/// assert!("sobol".parse::<StateSampler>().unwrap_err().to_string().contains("sobol"));
/// ```
impl std::str::FromStr for StateSampler {
    type Err = UnknownSampler;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [Self::Uniform, Self::Halton, Self::HaltonShifted]
            .into_iter()
            .find(|v| v.name() == s || v.name().replace('-', "_") == s)
            .ok_or_else(|| UnknownSampler(s.to_string()))
    }
}

/// Dynamic-domain sampling (Yershova, Jaillet, Siméon & LaValle 2005), as VAMP runs it:
/// a sample is skipped when it lies farther than the nearest state's domain radius.
/// Every state starts unbounded; a failed extension from it sets its radius to `radius`
/// (or shrinks an existing one by `alpha`, not below `min_radius`), a successful one
/// grows a bounded radius by `alpha`. Skipped samples cost a nearest-neighbour search
/// but no collision checks, which is the point near obstacles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DynamicDomain {
    /// Radius given to a state after its first failed extension (m or rad).
    pub radius: f64,
    /// Relative growth (success) or shrinkage (failure) of a bounded radius.
    pub alpha: f64,
    /// Smallest radius (m or rad).
    pub min_radius: f64,
}

impl Default for DynamicDomain {
    /// VAMP's defaults: radius 4, alpha 1e-4, minimum radius 1 (rad).
    fn default() -> Self {
        Self {
            radius: 4.0,
            alpha: 1e-4,
            min_radius: 1.0,
        }
    }
}

impl RrtConnectConfig {
    /// VAMP's RRTConnect settings for a 7-DoF arm, as its MotionBenchMaker figures were
    /// measured: range 1 rad, direct first try, balanced trees, dynamic domain.
    pub fn arm() -> Self {
        Self {
            range: 1.0,
            direct_first: true,
            balance: true,
            dynamic_domain: Some(DynamicDomain::default()),
            sampler: StateSampler::Uniform,
        }
    }
}

/// The RRTConnect planner. Returns the raw joined branches, not simplified.
#[derive(Debug, Clone, Copy, Default)]
pub struct RrtConnect {
    pub config: RrtConnectConfig,
}

impl RrtConnect {
    pub fn new(config: RrtConnectConfig) -> Self {
        Self { config }
    }
}

struct Tree<const D: usize> {
    nodes: Nearest<D>,
    parent: Vec<usize>,
    /// Dynamic-domain radius per state; infinite until an extension from it fails.
    radius: Vec<f64>,
}

#[derive(PartialEq)]
enum Grow {
    /// The sample lay outside the nearest state's dynamic domain: nothing was checked.
    Skipped,
    Trapped,
    Advanced,
    Reached,
}

impl<const D: usize> Tree<D> {
    fn rooted(q: [f64; D]) -> Self {
        let mut nodes = Nearest::new();
        nodes.push(q);
        Self {
            nodes,
            parent: vec![usize::MAX],
            radius: vec![f64::INFINITY],
        }
    }

    fn len(&self) -> usize {
        self.nodes.len()
    }

    /// One step of at most `range` from the nearest node towards `target`, under
    /// `domain` when given.
    fn grow(
        &mut self,
        si: &SpaceInformation<'_, D>,
        target: &[f64; D],
        range: f64,
        domain: Option<&DynamicDomain>,
    ) -> Grow {
        let near = self.nodes.nearest(target).expect("tree holds its root");
        let d = self.nodes.distance_to(near, target);
        if domain.is_some() && d > self.radius[near] {
            return Grow::Skipped;
        }
        let (new, reach) = if d > range {
            (
                si.space
                    .interpolate(self.nodes.get(near), target, range / d),
                false,
            )
        } else {
            (*target, true)
        };
        if !si.motion.check_motion(self.nodes.get(near), &new) {
            if let Some(dd) = domain {
                let r = &mut self.radius[near];
                *r = if r.is_infinite() {
                    dd.radius
                } else {
                    (*r * (1.0 - dd.alpha)).max(dd.min_radius)
                };
            }
            return Grow::Trapped;
        }
        if let Some(dd) = domain {
            let r = &mut self.radius[near];
            if r.is_finite() {
                *r *= 1.0 + dd.alpha;
            }
        }
        self.nodes.push(new);
        self.parent.push(near);
        self.radius.push(f64::INFINITY);
        if reach {
            Grow::Reached
        } else {
            Grow::Advanced
        }
    }
}

impl<const D: usize> Planner<D> for RrtConnect {
    fn name(&self) -> &'static str {
        "rrt_connect"
    }

    fn solve(
        &self,
        si: &SpaceInformation<'_, D>,
        start: [f64; D],
        goal: [f64; D],
        termination: &Termination,
        rng: &mut ChaCha8Rng,
    ) -> Result<Path<D>, PlanError> {
        self.search(si, start, goal, termination, rng).path
    }
}

/// A search's outcome with the work it took.
#[derive(Debug, Clone, PartialEq)]
pub struct Search<const D: usize> {
    /// The joined path, or why there is none.
    pub path: Result<Path<D>, PlanError>,
    /// Samples drawn (iterations of the main loop); 0 when the direct motion was free
    /// or an endpoint was invalid. What [`Termination::max_iterations`] caps.
    pub iterations: usize,
    /// States in the start tree and the goal tree when the search ended (roots
    /// included; `[0, 0]` when no tree was grown): what the nearest-neighbour queries
    /// searched, VAMP's `size`.
    pub tree_sizes: [usize; 2],
}

impl RrtConnect {
    /// [`Planner::solve`], also reporting the iterations used: the figure an iteration
    /// cap is chosen from (a cap, unlike the wall clock, ends a search at the same
    /// point on every machine).
    ///
    /// ```
    /// use ambient_planners::problem::Termination;
    /// use ambient_planners::rrt_connect::RrtConnect;
    /// use ambient_planners::space::BoxSpace;
    /// use ambient_planners::space_information::SpaceInformation;
    /// use ambient_planners::validity::{DiscreteMotionValidator, StateValidityChecker};
    /// use rand::SeedableRng;
    /// // The unit square without a wall at x = 0.5 below y = 0.8.
    /// struct Wall;
    /// impl StateValidityChecker<2> for Wall {
    ///     fn is_valid(&self, q: &[f64; 2]) -> bool {
    ///         !((q[0] - 0.5).abs() < 0.05 && q[1] < 0.8)
    ///     }
    /// }
    /// let motion = DiscreteMotionValidator { checker: &Wall, resolution: 0.01 };
    /// let si = SpaceInformation::new(BoxSpace::new([0.0; 2], [1.0; 2]), &Wall, &motion);
    /// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    /// let planner = RrtConnect::default();
    /// let s = planner.search(&si, [0.1, 0.1], [0.9, 0.1], &Termination::default(), &mut rng);
    /// assert!(s.path.is_ok() && s.iterations >= 1);
    /// // Capped below what it took, the same seed fails at the cap.
    /// let cap = Termination { max_iterations: s.iterations - 1, ..Termination::default() };
    /// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    /// assert!(planner.search(&si, [0.1, 0.1], [0.9, 0.1], &cap, &mut rng).path.is_err());
    /// ```
    pub fn search<const D: usize>(
        &self,
        si: &SpaceInformation<'_, D>,
        start: [f64; D],
        goal: [f64; D],
        termination: &Termination,
        rng: &mut ChaCha8Rng,
    ) -> Search<D> {
        if let Err(e) = check_endpoints(si, &start, &goal) {
            return Search {
                path: Err(e),
                iterations: 0,
                tree_sizes: [0, 0],
            };
        }
        let range = si.space.range_or_default(self.config.range);
        let t0 = Instant::now();
        if self.config.direct_first && si.motion.check_motion(&start, &goal) {
            return Search {
                path: Ok(Path {
                    states: vec![start, goal],
                }),
                iterations: 0,
                tree_sizes: [0, 0],
            };
        }
        let domain = self.config.dynamic_domain.as_ref();
        let mut halton = match self.config.sampler {
            StateSampler::Uniform => None,
            StateSampler::Halton => Some(Halton::<D>::new(None)),
            StateSampler::HaltonShifted => Some(Halton::<D>::randomised(rng)),
        };
        let mut trees = [Tree::rooted(start), Tree::rooted(goal)];
        // `a` is the tree that grows towards the sample this iteration.
        let mut a = 0;
        for iteration in 0..termination.max_iterations {
            if let Err(e) = termination.check(iteration, t0) {
                return Search {
                    path: Err(e),
                    iterations: iteration,
                    tree_sizes: sizes(&trees),
                };
            }
            if self.config.balance && trees[0].len() != trees[1].len() {
                a = usize::from(trees[1].len() < trees[0].len());
            }
            let sample = match halton.as_mut() {
                Some(h) => h.next(&si.space),
                None => si.space.sample_uniform(rng),
            };
            let b = 1 - a;
            let status = trees[a].grow(si, &sample, range, domain);
            if status == Grow::Advanced || status == Grow::Reached {
                let added = *trees[a].nodes.get(trees[a].len() - 1);
                // The connecting tree ignores its domains: connection is greedy.
                let mut status = trees[b].grow(si, &added, range, None);
                while status == Grow::Advanced {
                    status = trees[b].grow(si, &added, range, None);
                }
                if status == Grow::Reached {
                    return Search {
                        path: Ok(join(&trees)),
                        iterations: iteration + 1,
                        tree_sizes: sizes(&trees),
                    };
                }
            }
            a = b;
        }
        Search {
            path: Err(termination.exhausted()),
            iterations: termination.max_iterations,
            tree_sizes: sizes(&trees),
        }
    }
}

fn sizes<const D: usize>(trees: &[Tree<D>; 2]) -> [usize; 2] {
    [trees[0].len(), trees[1].len()]
}

/// Joins the two trees at their last nodes (which coincide) into a start-to-goal path.
fn join<const D: usize>(trees: &[Tree<D>; 2]) -> Path<D> {
    let from_start = trace(&trees[0].nodes, &trees[0].parent, trees[0].len() - 1);
    let mut from_goal = trace(&trees[1].nodes, &trees[1].parent, trees[1].len() - 1);
    from_goal.states.reverse();
    let mut states = from_start.states;
    // The connection state appears at the end of both branches.
    states.extend(from_goal.states.into_iter().skip(1));
    Path { states }
}

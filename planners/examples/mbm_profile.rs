//! Where native RRTConnect's time goes on each MotionBenchMaker scenario: iterations,
//! tree sizes, motion checks (and the configurations they test), and the share of the
//! plan time spent inside the motion validator, per scenario (medians over problems).
//!
//! cargo run --release -p ambient-planners --example mbm_profile -- scenes/assets/mbm/panda_mbm.json.gz [seed] [uniform|halton|halton-shifted]

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::time::Instant;

use ambient_planners::arm_validity::{ArmValidity, ARM_MOTION_SPACING};
use ambient_planners::prelude::*;
use ambient_planners::rrt_connect::StateSampler;
use ambient_scenes::arm::mbm::{load_problems, CylinderModel};
use rand::SeedableRng;

/// The arm validator, counting what each motion check costs.
struct Counting<'a> {
    arm: &'a ArmValidity,
    motions: AtomicU64,
    failed: AtomicU64,
    configurations: AtomicU64,
    nanos: AtomicU64,
}

impl StateValidityChecker<7> for Counting<'_> {
    fn is_valid(&self, q: &[f64; 7]) -> bool {
        self.arm.is_valid_slice(q)
    }
}

impl MotionValidator<7> for Counting<'_> {
    fn check_motion(&self, a: &[f64; 7], b: &[f64; 7]) -> bool {
        let t = Instant::now();
        let ok = self.arm.check_motion_slice(a, b);
        self.nanos.fetch_add(t.elapsed().as_nanos() as u64, Relaxed);
        self.motions.fetch_add(1, Relaxed);
        self.failed.fetch_add(u64::from(!ok), Relaxed);
        let d = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt();
        self.configurations
            .fetch_add((d / ARM_MOTION_SPACING).ceil() as u64, Relaxed);
        ok
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        0.0
    } else {
        v[v.len() / 2]
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .ok_or("usage: mbm_profile PROBLEMS.json[.gz] [seed] [uniform|halton|halton-shifted]")?;
    let seed: u64 = args.get(2).map_or(Ok(7), |s| s.parse())?;
    let problems = load_problems(path.as_ref(), CylinderModel::Vamp)?;
    let sampler: StateSampler = args.get(3).map_or("uniform", |s| s.as_str()).parse()?;
    let planner = RrtConnect::new(RrtConnectConfig {
        sampler,
        ..RrtConnectConfig::arm()
    });
    // scenario -> rows of (µs, iterations, tree states, motions, failed, configurations, validator share)
    let mut rows: BTreeMap<String, Vec<[f64; 7]>> = BTreeMap::new();
    for (k, p) in problems.iter().filter(|p| p.valid).enumerate() {
        let arm = ArmValidity::new(p.scene.checker(), ARM_MOTION_SPACING)?;
        let counting = Counting {
            arm: &arm,
            motions: AtomicU64::new(0),
            failed: AtomicU64::new(0),
            configurations: AtomicU64::new(0),
            nanos: AtomicU64::new(0),
        };
        let si = SpaceInformation::new(arm.space::<7>()?, &counting, &counting);
        let start: [f64; 7] = p.start.as_slice().try_into()?;
        let goal: [f64; 7] = p.goal.as_slice().try_into()?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + k as u64);
        let t = Instant::now();
        let s = planner.search(&si, start, goal, &Termination::default(), &mut rng);
        let total = t.elapsed().as_secs_f64();
        rows.entry(p.scenario.clone()).or_default().push([
            total * 1e6,
            s.iterations as f64,
            (s.tree_sizes[0] + s.tree_sizes[1]) as f64,
            counting.motions.load(Relaxed) as f64,
            counting.failed.load(Relaxed) as f64,
            counting.configurations.load(Relaxed) as f64,
            counting.nanos.load(Relaxed) as f64 * 1e-9 / total,
        ]);
    }
    println!("| scenario | problems | µs | iterations | tree states | motion checks | failed | configurations | in validator |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (name, r) in &rows {
        let col = |i: usize| median(r.iter().map(|x| x[i]).collect());
        let mean = |i: usize| r.iter().map(|x| x[i]).sum::<f64>() / r.len() as f64;
        println!(
            "| {name} | {} | {:.0} (mean {:.0}) | {:.0} (mean {:.0}) | {:.0} (mean {:.0}) | {:.0} (mean {:.0}) | {:.0} | {:.0} (mean {:.0}) | {:.0} % |",
            r.len(),
            col(0), mean(0), col(1), mean(1), col(2), mean(2), col(3), mean(3), col(4), col(5), mean(5),
            100.0 * col(6)
        );
    }
    Ok(())
}

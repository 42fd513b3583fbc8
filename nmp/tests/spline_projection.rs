//! The B-spline projection of sampled plans: exact on the curves it can represent, a
//! projection (applying it twice changes nothing), the ends kept, noise removed, and the
//! tensor path equal to the f64 reference. SciPy's constrained least squares checks it
//! end to end (`tests/eval_cli.rs`, `python/ambient_ref/spline_projection.py`).

use ambient_nmp::spline_projection::{project_plan, SplineProjection};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tch::{Kind, Tensor};

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn cubic_polynomials_are_reproduced_exactly() {
    // Every cubic in s lies in the spline space and its ends are its own, so the least
    // squares residual is zero: a wrong basis, knot vector or pinning would leave one.
    for (h, k) in [(16, 4), (64, 8), (100, 12), (100, 40)] {
        let p = SplineProjection::new(k).matrix(h).unwrap();
        let plan: Vec<f64> = (0..h)
            .flat_map(|i| {
                let s = i as f64 / (h - 1) as f64;
                [
                    1.0 - 2.0 * s + 3.0 * s * s - 4.0 * s.powi(3),
                    0.5 + s.powi(3),
                ]
            })
            .collect();
        let out = project_plan(&p, &plan, 2);
        assert!(max_abs_diff(&out, &plan) < 1e-9, "H = {h}, K = {k}");
    }
}

#[test]
fn it_is_a_projection_that_keeps_the_ends_and_removes_noise() {
    let (h, k, dof) = (100, 12, 7);
    let proj = SplineProjection::new(k);
    let p = proj.matrix(h).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // A smooth plan (a spline of K control points) plus white noise of σ = 0.01 rad.
    let control: Vec<f64> = (0..k * dof).map(|_| rng.gen_range(-2.0..2.0)).collect();
    let basis = ambient_planners::trajopt::bspline::BsplineBasis::new(4, k);
    let clean: Vec<f64> = (0..h)
        .flat_map(|i| {
            let (first, w) = basis.evaluate(i as f64 / (h - 1) as f64);
            let control = &control;
            (0..dof).map(move |j| {
                w.iter()
                    .enumerate()
                    .map(|(m, v)| v * control[(first + m) * dof + j])
                    .sum()
            })
        })
        .collect();
    let sigma = 0.01;
    let noisy: Vec<f64> = clean
        .iter()
        .map(|v| {
            // Box–Muller: one standard normal per value.
            let (u1, u2): (f64, f64) = (rng.gen_range(1e-12..1.0), rng.gen());
            v + sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        })
        .collect();
    let once = project_plan(&p, &noisy, dof);
    let twice = project_plan(&p, &once, dof);
    assert!(max_abs_diff(&once, &twice) < 1e-9, "P · P = P");
    assert!(
        max_abs_diff(&once[..dof], &noisy[..dof]) < 1e-12,
        "start kept"
    );
    assert!(
        max_abs_diff(&once[(h - 1) * dof..], &noisy[(h - 1) * dof..]) < 1e-12,
        "goal kept"
    );
    // The fit keeps K − 2 free values per joint, so the noise left is about
    // σ √((K − 2) / H) ≈ 0.32 σ in RMS; the raw plan's is σ.
    let rms = |a: &[f64]| {
        (a.iter()
            .zip(&clean)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            / a.len() as f64)
            .sqrt()
    };
    assert!(rms(&noisy) > 0.9 * sigma);
    assert!(
        rms(&once) < 0.45 * sigma,
        "noise left {} of σ = {sigma}",
        rms(&once)
    );
}

#[test]
fn the_tensor_path_equals_the_f64_reference_on_batches_of_plans() {
    let (q, n, h, dof) = (2, 3, 64, 2);
    let proj = SplineProjection::new(8);
    let p = proj.matrix(h).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let plans: Vec<f32> = (0..q * n * h * dof)
        .map(|_| rng.gen_range(-3.0..3.0))
        .collect();
    let t = Tensor::from_slice(&plans).reshape([q as i64, n as i64, h as i64, dof as i64]);
    let out = proj.apply(&t).unwrap();
    assert_eq!(out.size(), t.size());
    assert_eq!(out.kind(), Kind::Float);
    let got = Vec::<f32>::try_from(out.flatten(0, -1)).unwrap();
    for (i, plan) in plans.chunks(h * dof).enumerate() {
        let plan: Vec<f64> = plan.iter().map(|&v| v as f64).collect();
        let want = project_plan(&p, &plan, dof);
        let got: Vec<f64> = got[i * h * dof..(i + 1) * h * dof]
            .iter()
            .map(|&v| v as f64)
            .collect();
        assert!(max_abs_diff(&got, &want) < 1e-4, "plan {i}");
    }
}

#[test]
fn too_few_or_too_many_control_points_are_named() {
    let e = SplineProjection::new(3).check(64).unwrap_err();
    assert!(
        e.contains("control_points = 3") && e.contains("at least 4"),
        "{e}"
    );
    let e = SplineProjection::new(65).matrix(64).unwrap_err();
    assert!(
        e.contains("control_points = 65") && e.contains("64 waypoints"),
        "{e}"
    );
    let e = SplineProjection::new(80)
        .apply(&Tensor::zeros([1, 64, 2], (Kind::Float, tch::Device::Cpu)))
        .unwrap_err();
    assert!(e.contains("64 waypoints"), "{e}");
}

#[test]
fn read_out_at_other_waypoints_it_is_the_same_fitted_curve() {
    // With W = 2H − 1 output waypoints every other one falls on a sampled time
    // (2i / (2H − 2) = i / (H − 1)), so there the read-out must equal the square
    // projection's value: the same fit, only evaluated elsewhere. A read-out that
    // refitted, dropped the pinned ends or spaced its times differently would differ.
    let (h, k, dof) = (24, 6, 3);
    let square = SplineProjection::new(k).matrix(h).unwrap();
    let wide = SplineProjection {
        waypoints: Some(2 * h - 1),
        ..SplineProjection::new(k)
    };
    let p = wide.matrix(h).unwrap();
    assert_eq!(p.len(), (2 * h - 1) * h);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let plan: Vec<f64> = (0..h * dof).map(|_| rng.gen_range(-2.0..2.0)).collect();
    let (on, out) = (
        project_plan(&square, &plan, dof),
        project_plan(&p, &plan, dof),
    );
    assert_eq!(out.len(), (2 * h - 1) * dof);
    for i in 0..h {
        let (a, b) = (
            &on[i * dof..(i + 1) * dof],
            &out[2 * i * dof..(2 * i + 1) * dof],
        );
        assert!(
            max_abs_diff(a, b) < 1e-9,
            "waypoint {i}: {a:?} against {b:?}"
        );
    }
    // The ends are the plan's, and fewer waypoints than sampled work too.
    let short = SplineProjection {
        waypoints: Some(5),
        ..SplineProjection::new(k)
    };
    let t = Tensor::from_slice(&plan).reshape([1, h as i64, dof as i64]);
    let got = short.apply(&t).unwrap();
    assert_eq!(got.size(), [1, 5, dof as i64]);
    let got = Vec::<f64>::try_from(got.flatten(0, -1)).unwrap();
    assert!(max_abs_diff(&got[..dof], &plan[..dof]) < 1e-9);
    assert!(max_abs_diff(&got[4 * dof..], &plan[(h - 1) * dof..]) < 1e-9);
    let e = SplineProjection {
        waypoints: Some(1),
        ..SplineProjection::new(k)
    }
    .check(h)
    .unwrap_err();
    assert!(
        e.contains("waypoints = 1") && e.contains("at least 2"),
        "{e}"
    );
}

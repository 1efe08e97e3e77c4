//! LWPR beyond the conformance tasks: bad input, persistence, several outputs, normalisation,
//! projections, pruning, kernels, and the exactness of skipping far fields.

use labyrinth::learning::lwpr::tasks::{self, SplitMix64};
use labyrinth::learning::lwpr::{Kernel, Lwpr, LwprError};
use proptest::prelude::*;

fn wave(x: &[f64]) -> f64 {
    x.iter()
        .enumerate()
        .map(|(i, v)| ((i + 1) as f64 * v).sin())
        .sum()
}

fn trained(n_in: usize, samples: usize, seed: u64) -> Lwpr {
    let mut model = Lwpr::new(n_in, 1).unwrap();
    model.params_mut().set("init_D", "10").unwrap();
    let mut rng = SplitMix64::new(seed);
    for _ in 0..samples {
        let x: Vec<f64> = (0..n_in).map(|_| 2.0 * rng.u01() - 1.0).collect();
        model.update(&x, &[wave(&x) + 0.05 * rng.gauss()]).unwrap();
    }
    model
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn predictions_are_finite(data in prop::collection::vec((-5.0f64..5.0, -5.0f64..5.0, -10.0f64..10.0), 1..300),
                              queries in prop::collection::vec((-50.0f64..50.0, -50.0f64..50.0), 1..20)) {
        let mut model = Lwpr::new(2, 1).unwrap();
        for (a, b, y) in &data {
            let yp = model.update(&[*a, *b], &[*y]).unwrap();
            prop_assert!(yp[0].is_finite());
        }
        for (a, b) in &queries {
            let p = model.predict_conf(&[*a, *b], 0.001).unwrap();
            prop_assert!(p.y[0].is_finite() && p.conf[0].is_finite());
        }
    }

    #[test]
    fn save_load_predicts_identically(seed in 0u64..1000, n_in in 1usize..4) {
        let mut model = trained(n_in, 400, seed);
        let mut loaded = Lwpr::from_ron(&model.to_ron().unwrap()).unwrap();
        let mut rng = SplitMix64::new(seed + 1);
        for _ in 0..50 {
            let x: Vec<f64> = (0..n_in).map(|_| 2.0 * rng.u01() - 1.0).collect();
            prop_assert_eq!(model.predict_conf(&x, 0.001).unwrap(), loaded.predict_conf(&x, 0.001).unwrap());
            // Training goes on identically too.
            prop_assert_eq!(model.update(&x, &[wave(&x)]).unwrap(), loaded.update(&x, &[wave(&x)]).unwrap());
        }
    }

    #[test]
    fn nan_and_inf_are_rejected_and_change_nothing(seed in 0u64..1000, bad in prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY]), at in 0usize..3) {
        let mut model = trained(2, 200, seed);
        let before = model.to_ron().unwrap();
        let mut x = vec![0.1, -0.2];
        let mut y = vec![0.3];
        if at < 2 { x[at] = bad } else { y[0] = bad }
        let err = model.update(&x, &y).unwrap_err();
        prop_assert!(matches!(err, LwprError::NonFinite { .. }), "{}", err);
        prop_assert_eq!(model.to_ron().unwrap(), before);
        if at < 2 {
            prop_assert!(model.predict(&x, 0.001).is_err());
        }
    }
}

#[test]
fn wrong_lengths_are_rejected() {
    let mut model = Lwpr::new(2, 1).unwrap();
    assert!(matches!(
        model.update(&[1.0], &[1.0]),
        Err(LwprError::WrongLength { what: "x", .. })
    ));
    assert!(matches!(
        model.update(&[1.0, 2.0], &[]),
        Err(LwprError::WrongLength { what: "y", .. })
    ));
    assert!(model.predict(&[1.0, 2.0, 3.0], 0.001).is_err());
    assert_eq!(model.n_data(), 0);
}

#[test]
fn learns_cross_to_the_reference_accuracy() {
    // Independent of the trace: a fresh seed must land in the reference's range over seeds.
    let mut rng = SplitMix64::new(11);
    let train: Vec<_> = (0..500).map(|_| tasks::cross_sample(&mut rng)).collect();
    let mut model = tasks::cross_model();
    for _ in 0..20 {
        for i in rng.permutation(500) {
            model.update(&train[i].0, &[train[i].1]).unwrap();
        }
    }
    let grid = tasks::test_grid();
    let ys: Vec<f64> = grid.iter().map(|x| tasks::cross(x[0], x[1])).collect();
    let mean = ys.iter().sum::<f64>() / ys.len() as f64;
    let var = ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / ys.len() as f64;
    let mse = grid
        .iter()
        .zip(&ys)
        .map(|(x, y)| (model.predict(x, 0.001).unwrap()[0] - y).powi(2))
        .sum::<f64>()
        / ys.len() as f64;
    let nmse = mse / var;
    assert!((0.015..0.07).contains(&nmse), "nMSE {nmse}");
}

#[test]
fn outputs_are_independent_sub_models() {
    let mut both = Lwpr::new(2, 2).unwrap();
    let mut first = Lwpr::new(2, 1).unwrap();
    let mut second = Lwpr::new(2, 1).unwrap();
    let mut rng = SplitMix64::new(5);
    for _ in 0..3000 {
        let (x, y) = tasks::cross_sample(&mut rng);
        let y2 = x[0] * x[1];
        let p = both.update(&x, &[y, y2]).unwrap();
        assert_eq!(p[0], first.update(&x, &[y]).unwrap()[0]);
        assert_eq!(p[1], second.update(&x, &[y2]).unwrap()[0]);
    }
    assert_eq!(
        both.num_rfs(),
        vec![first.num_rfs()[0], second.num_rfs()[0]]
    );
}

#[test]
fn normalisation_rescales_exactly() {
    // Powers of two scale without rounding, so the models agree bit for bit.
    let mut plain = Lwpr::new(2, 1).unwrap();
    let mut scaled = Lwpr::new(2, 1).unwrap();
    scaled.params_mut().set("norm_in", "4,0.5").unwrap();
    scaled.params_mut().set("norm_out", "8").unwrap();
    let mut rng = SplitMix64::new(2);
    for _ in 0..2000 {
        let (x, y) = tasks::cross_sample(&mut rng);
        let a = plain.update(&x, &[y]).unwrap()[0];
        let b = scaled
            .update(&[x[0] * 4.0, x[1] * 0.5], &[y * 8.0])
            .unwrap()[0];
        assert_eq!(a * 8.0, b);
    }
}

#[test]
fn projections_are_added_in_four_dimensions() {
    let model = trained(4, 20_000, 3);
    let max_reg = model
        .receptive_fields(0)
        .iter()
        .map(|rf| rf.n_reg)
        .max()
        .unwrap();
    assert!(max_reg >= 3, "no field grew past 2 projections");
}

#[test]
fn overlapping_fields_are_pruned() {
    let mut model = Lwpr::new(1, 1).unwrap();
    // Fields that start narrow and widen overlap more and more; a low w_prune removes them.
    model.params_mut().set("init_D", "400").unwrap();
    model.params_mut().set("w_prune", "0.3").unwrap();
    model.params_mut().set("penalty", "1e-2").unwrap();
    let mut rng = SplitMix64::new(9);
    for _ in 0..20_000 {
        let x = 2.0 * rng.u01() - 1.0;
        model.update(&[x], &[(3.0 * x).sin()]).unwrap();
    }
    assert!(
        model.sub_models()[0].n_pruned > 0,
        "{} fields, none pruned",
        model.num_rfs()[0]
    );
    let y = model.predict(&[0.3], 0.001).unwrap()[0];
    assert!((y - 0.9f64.sin()).abs() < 0.1, "{y}");
}

#[test]
fn bisquare_kernel_learns() {
    let mut model = Lwpr::new(1, 1).unwrap();
    model.params_mut().kernel = Kernel::Bisquare;
    model.params_mut().set("init_D", "20").unwrap();
    let mut rng = SplitMix64::new(4);
    for _ in 0..5000 {
        let x = 2.0 * rng.u01() - 1.0;
        model.update(&[x], &[(3.0 * x).sin()]).unwrap();
    }
    for x in [-0.7, -0.2, 0.4, 0.8] {
        let y = model.predict(&[x], 0.001).unwrap()[0];
        assert!((y - (3.0 * x).sin()).abs() < 0.1, "at {x}: {y}");
    }
}

#[test]
fn skipping_far_fields_is_exact_in_every_mode() {
    for (diag, meta, kernel) in [
        (true, false, Kernel::Gaussian),
        (false, true, Kernel::Gaussian),
        (true, true, Kernel::Bisquare),
        (false, false, Kernel::Bisquare),
    ] {
        let make = || {
            let mut m = Lwpr::new(3, 2).unwrap();
            let p = m.params_mut();
            p.diag_only = diag;
            p.meta = meta;
            p.kernel = kernel;
            p.set("init_D", "30").unwrap();
            p.set("w_prune", "0.7").unwrap();
            m
        };
        let (mut fast, mut full) = (make(), make());
        full.set_pruning_far_fields(false);
        let mut rng = SplitMix64::new(21);
        for _ in 0..4000 {
            let x: Vec<f64> = (0..3).map(|_| 2.0 * rng.u01() - 1.0).collect();
            let y = [wave(&x), x[0] * x[2]];
            assert_eq!(fast.update(&x, &y).unwrap(), full.update(&x, &y).unwrap());
        }
        assert_eq!(fast.num_rfs(), full.num_rfs());
        for _ in 0..300 {
            let x: Vec<f64> = (0..3).map(|_| 2.4 * rng.u01() - 1.2).collect();
            for cutoff in [0.0, 0.001, 0.2, 0.9] {
                assert_eq!(
                    fast.predict_conf(&x, cutoff).unwrap(),
                    full.predict_conf(&x, cutoff).unwrap()
                );
            }
        }
    }
}

#[test]
fn unknown_or_bad_parameters_are_refused() {
    let mut model = Lwpr::new(2, 1).unwrap();
    let p = model.params_mut();
    assert!(p.set("w_gen", "2").is_err());
    assert!(p.set("init_D", "1,2,3").is_err());
    assert!(p.set("init_D", "1,2,2,1").is_err(), "not positive definite");
    assert!(p.set("colour", "blue").is_err());
    p.set("init_D", "4,1,1,3").unwrap();
    assert_eq!(p.init_d, vec![4.0, 1.0, 1.0, 3.0]);
}

/// `predict_covered` tells a region no field covers (None) from a prediction, and agrees with
/// `predict` where a field does; `predict` gives 0 there, as the reference does.
#[test]
fn uncovered_queries_are_told_apart_from_predictions() {
    let model = trained(2, 2000, 7);
    let inside = [0.3, -0.2];
    let far = [40.0, 40.0];
    let covered = model.predict_covered(&inside, 0.2).unwrap()[0];
    assert_eq!(covered, Some(model.predict(&inside, 0.2).unwrap()[0]));
    assert!(
        (covered.unwrap() - wave(&inside)).abs() < 0.2,
        "{covered:?}"
    );
    assert_eq!(model.predict_covered(&far, 0.2).unwrap(), vec![None]);
    assert_eq!(model.predict(&far, 0.2).unwrap(), vec![0.0]);
    assert_eq!(
        Lwpr::new(2, 1)
            .unwrap()
            .predict_covered(&inside, 0.001)
            .unwrap(),
        vec![None]
    );
}

/// With `extrapolation_sd`, a field whose metric is wider than its data answers a query far
/// outside the data as it would at the data's edge, not by extending its slope; inside the data
/// nothing changes, and the setting survives a save and a load.
#[test]
fn a_bounded_field_does_not_extrapolate_its_slope() {
    let train = |bound: Option<f64>| {
        let mut model = Lwpr::new(2, 1).unwrap();
        let p = model.params_mut();
        // One wide field that keeps its metric, fitted on a narrow band of x₂.
        p.set("init_D", "0.1").unwrap();
        p.set("update_D", "false").unwrap();
        p.extrapolation_sd = bound;
        let mut rng = SplitMix64::new(3);
        for _ in 0..2000 {
            let x = [2.0 * rng.u01() - 1.0, 0.1 * rng.u01()];
            model.update(&x, &[x[0] + 10.0 * x[1]]).unwrap();
        }
        model
    };
    let (free, bounded) = (train(None), train(Some(3.0)));
    let far = [0.0, 2.0];
    let unbounded = free.predict(&far, 0.001).unwrap()[0];
    let at_edge = bounded.predict(&far, 0.001).unwrap()[0];
    assert!(
        unbounded > 10.0,
        "the slope extended to x₂ = 2: {unbounded}"
    );
    // 3 σ of a uniform band [0, 0.1] reaches x₂ ≈ 0.137, where the fit gives about 1.4.
    assert!((0.5..2.0).contains(&at_edge), "{at_edge}");
    let inside = [0.3, 0.05];
    assert_eq!(
        free.predict(&inside, 0.001).unwrap(),
        bounded.predict(&inside, 0.001).unwrap()
    );
    let reloaded = Lwpr::from_ron(&bounded.to_ron().unwrap()).unwrap();
    assert_eq!(reloaded.params().extrapolation_sd, Some(3.0));
    let mut refused = Lwpr::new(2, 1).unwrap();
    assert!(refused.params_mut().set("extrapolation_sd", "-1").is_err());
    refused.params_mut().set("extrapolation_sd", "2.5").unwrap();
    assert_eq!(refused.params().extrapolation_sd, Some(2.5));
}

/// With `extrapolation_sd_in`, each input has its own bound: the same narrow band of x₂ fitted,
/// a far query extends the slope to the wider bound of x₂ and stops there, while x₁ keeps the
/// common one; the bounds survive a save and a load, and a wrong count or a non-positive bound
/// is refused.
#[test]
fn each_input_can_have_its_own_extrapolation_bound() {
    let train = |per_input: &str| {
        let mut model = Lwpr::new(2, 1).unwrap();
        let p = model.params_mut();
        p.set("init_D", "0.1").unwrap();
        p.set("update_D", "false").unwrap();
        p.set("extrapolation_sd", "3").unwrap();
        if !per_input.is_empty() {
            p.set("extrapolation_sd_in", per_input).unwrap();
        }
        let mut rng = SplitMix64::new(3);
        for _ in 0..2000 {
            let x = [0.1 * rng.u01(), 0.1 * rng.u01()];
            model.update(&x, &[x[0] + 10.0 * x[1]]).unwrap();
        }
        model
    };
    let (common, wider) = (train(""), train("3, 6"));
    let far_in_x2 = [0.05, 2.0];
    let at_3 = common.predict(&far_in_x2, 0.001).unwrap()[0];
    let at_6 = wider.predict(&far_in_x2, 0.001).unwrap()[0];
    // A uniform band [0, 0.1] has σ ≈ 0.029: 3 σ reaches x₂ ≈ 0.137, 6 σ ≈ 0.223, where the
    // fit gives about 1.4 and 2.3.
    assert!((1.0..1.8).contains(&at_3), "{at_3}");
    assert!((1.9..2.7).contains(&at_6), "{at_6}");
    let far_in_x1 = [2.0, 0.05];
    assert_eq!(
        common.predict(&far_in_x1, 0.001).unwrap(),
        wider.predict(&far_in_x1, 0.001).unwrap()
    );
    let reloaded = Lwpr::from_ron(&wider.to_ron().unwrap()).unwrap();
    assert_eq!(reloaded.params().extrapolation_sd_in, vec![3.0, 6.0]);
    let mut refused = Lwpr::new(2, 1).unwrap();
    assert!(
        refused
            .params_mut()
            .set("extrapolation_sd_in", "3")
            .is_err()
    );
    assert!(
        refused
            .params_mut()
            .set("extrapolation_sd_in", "3, 0")
            .is_err()
    );
    let mut text = wider.to_ron().unwrap();
    text = text.replace("extrapolation_sd_in: [", "extrapolation_sd_in: [1.0, ");
    let err = Lwpr::from_ron(&text).unwrap_err().to_string();
    assert!(err.contains("extrapolation_sd_in"), "{err}");
}

/// With `weight_by_fit`, a field that fits its data badly (a wide one averaging two regimes)
/// does not outvote a well-fitting local field that is about as activated: the prediction is
/// the local field's. Which queries are covered does not change, and the setting survives a
/// save and a load.
#[test]
fn a_badly_fitting_wide_field_does_not_outvote_a_good_local_one() {
    let train = |by_fit: bool| {
        let mut model = Lwpr::new(1, 1).unwrap();
        let p = model.params_mut();
        p.set("update_D", "false").unwrap();
        p.weight_by_fit = by_fit;
        // The target is −1 except on a plateau [0.3, 0.7] (+1). A narrow field on the plateau …
        let target = |x: f64| if (0.3..=0.7).contains(&x) { 1.0 } else { -1.0 };
        let mut rng = SplitMix64::new(5);
        let sample = |model: &mut Lwpr, x: f64| model.update(&[x], &[target(x)]).unwrap();
        p.set("init_D", "400").unwrap();
        for _ in 0..500 {
            sample(&mut model, 0.45 + 0.1 * rng.u01());
        }
        // … then a wide one over the whole range (created far from the plateau, so it does not
        // copy the narrow one's metric), and data over the whole range for both.
        model.params_mut().set("init_D", "0.1").unwrap();
        sample(&mut model, -0.8);
        for _ in 0..4000 {
            sample(&mut model, 2.0 * rng.u01() - 1.0);
        }
        model
    };
    let (by_activation, by_fit) = (train(false), train(true));
    assert_eq!(by_activation.num_rfs(), vec![2]);
    assert_eq!(by_fit.num_rfs(), vec![2]);
    let on_plateau = [0.5];
    let averaged = by_activation.predict(&on_plateau, 0.001).unwrap()[0];
    let weighed = by_fit.predict(&on_plateau, 0.001).unwrap()[0];
    assert!(
        averaged < 0.5,
        "the wide field pulls the average down: {averaged}"
    );
    assert!(
        (weighed - 1.0).abs() < 0.1,
        "the local field's answer: {weighed}"
    );
    // Away from the plateau only the wide field is activated, and both answer alike.
    let away = [-0.8];
    let (a, b) = (
        by_activation.predict_covered(&away, 0.2).unwrap()[0],
        by_fit.predict_covered(&away, 0.2).unwrap()[0],
    );
    assert!(a.is_some() && b.is_some());
    assert!((a.unwrap() - b.unwrap()).abs() < 0.05, "{a:?} {b:?}");
    let reloaded = Lwpr::from_ron(&by_fit.to_ron().unwrap()).unwrap();
    assert!(reloaded.params().weight_by_fit);
    assert_eq!(reloaded.predict(&on_plateau, 0.001).unwrap()[0], weighed);
    let mut set = Lwpr::new(1, 1).unwrap();
    set.params_mut().set("weight_by_fit", "true").unwrap();
    assert!(set.params().weight_by_fit);
    assert!(set.params_mut().set("weight_by_fit", "maybe").is_err());
}

//! The Kalman filter against the simulated board and against its own model: velocity far better
//! than differencing, consistent covariance, robust to dropouts and outliers.

use labyrinth::estimation::{AxisFilter, AxisModel, Discretisation, FilterTuning, State};
use labyrinth::level::find_level;
use labyrinth::rng::SplitMix64;
use labyrinth::sim::{BoardSim, RunStatus, SimConfig};

const T: f64 = 0.02;

struct Tick {
    truth_p: [f64; 2],
    truth_v: [f64; 2],
    measured: Option<[f64; 2]>,
}

/// A sim run on the flat board with a PD hold near the centre plus a multisine, measured with
/// noise σ, dropouts and outliers; the filters run along and their estimates are returned.
fn run(
    seconds: f64,
    sigma: f64,
    dropout: f64,
    outliers: f64,
    seed: u64,
) -> (Vec<Tick>, Vec<[State; 2]>) {
    let level = find_level("flat-sine").unwrap();
    let mut sim = BoardSim::new(&level, SimConfig::default()).unwrap();
    let centre = [0.138, 0.1155];
    sim.place_ball(centre, [0.0, 0.0]);
    let mut rng = SplitMix64::new(seed);
    let model = AxisModel::default().discretise(T, Discretisation::ZeroOrderHold);
    let tuning = FilterTuning {
        measurement_sigma: sigma,
        ..FilterTuning::default()
    };
    let mut filters: Option<[AxisFilter; 2]> = None;
    let (mut ticks, mut estimates) = (Vec::new(), Vec::new());
    for k in 0..(seconds / T) as usize {
        let b = sim.ball();
        let mut measured = if rng.u01() < dropout {
            None
        } else {
            Some([
                b.position[0] + sigma * rng.gauss(),
                b.position[1] + sigma * rng.gauss(),
            ])
        };
        if let Some(m) = measured.as_mut()
            && rng.u01() < outliers
        {
            m[0] += 0.025 * (rng.u01() - 0.5).signum();
        }
        // The filters start at the first measurement, as the Estimate stage's do: they are
        // never told where the ball truly is.
        if filters.is_none()
            && let Some(m) = measured
        {
            filters = Some([
                AxisFilter::new(model, tuning, m[0], 2),
                AxisFilter::new(model, tuning, m[1], 2),
            ]);
        } else if let (Some(filters), Some(m)) = (filters.as_mut(), measured) {
            for (i, f) in filters.iter_mut().enumerate() {
                f.update(m[i], f.tick());
            }
        }
        let Some(filters) = filters.as_mut() else {
            sim.advance([0.0, 0.0], T);
            continue;
        };
        estimates.push([*filters[0].state(), *filters[1].state()]);
        ticks.push(Tick {
            truth_p: b.position,
            truth_v: b.velocity,
            measured,
        });
        // The controller sees only the estimate, as in the real loop.
        let t = k as f64 * T;
        let mut u = [0.0; 2];
        for i in 0..2 {
            let s = filters[i].state();
            u[i] = -(s[0] - centre[i]) - 0.4 * s[1]
                + 0.02 * (2.3 * t + i as f64).sin()
                + 0.01 * (7.1 * t).sin();
        }
        for (i, f) in filters.iter_mut().enumerate() {
            f.predict(u[i]);
        }
        sim.advance(u, T);
        assert_eq!(sim.status(), RunStatus::Rolling, "the ball left the board");
    }
    (ticks, estimates)
}

#[test]
fn velocity_is_fifteen_times_better_than_differencing() {
    let (ticks, est) = run(60.0, 0.0005, 0.0, 0.0, 1);
    let (mut kf, mut diff, mut n) = (0.0, 0.0, 0);
    for k in 50..ticks.len() {
        let (Some(a), Some(b)) = (ticks[k].measured, ticks[k - 1].measured) else {
            continue;
        };
        for i in 0..2 {
            let v = ticks[k].truth_v[i];
            kf += (est[k][i][1] - v).powi(2);
            diff += ((a[i] - b[i]) / T - v).powi(2);
        }
        n += 2;
    }
    let (kf, diff) = ((kf / n as f64).sqrt(), (diff / n as f64).sqrt());
    eprintln!(
        "velocity RMS error: Kalman {:.2} mm/s, difference quotient {:.2} mm/s",
        kf * 1e3,
        diff * 1e3
    );
    // The README reports 18× (2.0 against 35.7 mm/s).
    assert!(kf * 15.0 < diff, "Kalman {kf} vs difference {diff}");
}

#[test]
fn dropouts_and_outliers_keep_the_position_within_a_third_of_a_millimetre() {
    let (ticks, est) = run(60.0, 0.0005, 0.3, 0.01, 2);
    let outliers = ticks
        .iter()
        .filter(|t| {
            t.measured
                .is_some_and(|m| (m[0] - t.truth_p[0]).abs() > 0.02)
        })
        .count();
    assert!(outliers > 10, "the run must contain outliers ({outliers})");
    let mut se = 0.0;
    for (t, e) in ticks.iter().zip(&est).skip(50) {
        se += (e[0][0] - t.truth_p[0]).powi(2) + (e[1][0] - t.truth_p[1]).powi(2);
    }
    let rms = (se / (2 * (ticks.len() - 50)) as f64).sqrt();
    eprintln!(
        "position RMS with 30 % dropouts and 1 % outliers: {:.3} mm",
        rms * 1e3
    );
    // The README reports 0.28 mm.
    assert!(rms < 0.00033, "{rms}");
}

#[test]
fn the_filter_is_consistent_on_its_own_model() {
    // Simulate the model itself with exactly the noise the filter assumes; the normalised
    // estimation error squared of (y, ẏ) must then average 2 (its degrees of freedom).
    let axis = AxisModel::default();
    let model = axis.discretise(T, Discretisation::ZeroOrderHold);
    let tuning = FilterTuning::default();
    let mut rng = SplitMix64::new(9);
    let mut x = State::from([0.1, 0.0, 0.0, 0.0, 0.004]);
    let mut filter = AxisFilter::new(model, tuning, 0.1, 0);
    let (mut sum, mut n) = (0.0, 0);
    for k in 0..20_000 {
        let z = x[0] + tuning.measurement_sigma * rng.gauss();
        filter.update(z, filter.tick());
        if k > 200 {
            sum += filter.nees(&[x[0], x[1]], &[0, 1]);
            n += 1;
        }
        let u = -filter.state()[0] - 0.4 * filter.state()[1] + 0.02 * (0.05 * k as f64).sin();
        filter.predict(u);
        let (wa, ws, wo) = (
            tuning.ball_accel_sigma * rng.gauss(),
            tuning.servo_accel_sigma * rng.gauss(),
            tuning.offset_walk * T.sqrt() * rng.gauss(),
        );
        x = model.step(&x, u);
        x[0] += T * T / 2.0 * wa;
        x[1] += T * wa;
        x[2] += T * T / 2.0 * ws;
        x[3] += T * ws;
        x[4] += wo;
    }
    let mean = sum / n as f64;
    eprintln!("mean NEES of (y, ẏ): {mean:.3} (expected 2)");
    assert!((1.7..2.35).contains(&mean), "{mean}");
}

#[test]
fn a_late_measurement_is_applied_where_it_belongs() {
    // The same measurements, once on time and once two ticks late, end in the same estimate.
    let model = AxisModel::default().discretise(T, Discretisation::ZeroOrderHold);
    let tuning = FilterTuning::default();
    let (mut on_time, mut late) = (
        AxisFilter::new(model, tuning, 0.0, 2),
        AxisFilter::new(model, tuning, 0.0, 2),
    );
    let zs: Vec<f64> = (0..100).map(|k| 0.001 * k as f64).collect();
    for k in 0..100usize {
        on_time.update(zs[k], k as u64);
        if k >= 2 {
            late.update(zs[k - 2], (k - 2) as u64);
        }
        on_time.predict(0.01);
        late.predict(0.01);
    }
    // Catch the late one up with the last two measurements.
    late.update(zs[98], 98);
    late.update(zs[99], 99);
    let d = (on_time.state() - late.state()).norm();
    assert!(d < 1e-9, "{d}");
}

/// With backlash in its model, the filter's plate stays where it is while the horn reverses
/// through the play, then follows the horn again one gap behind; without, plate and horn agree.
#[test]
fn the_filter_carries_the_plate_through_the_play_on_a_reversal() {
    let play = 0.0087;
    let model = AxisModel {
        backlash_rad: play,
        ..AxisModel::default()
    };
    let mut filter = AxisFilter::new(
        model.discretise(T, Discretisation::ZeroOrderHold),
        FilterTuning::default(),
        0.1,
        2,
    );
    let settle = |f: &mut AxisFilter, u: f64| {
        for _ in 0..25 {
            f.predict(u);
        }
    };
    settle(&mut filter, 0.05);
    let horn = filter.state()[2];
    // Pushed forward: the plate trails the horn by the play.
    assert!(
        (filter.plate_angle() - (horn - play)).abs() < 1e-3,
        "{horn}"
    );
    let plate = filter.plate_angle();
    // Back by less than the gap: the horn moves, the plate stays.
    settle(&mut filter, 0.05 - play);
    assert!((filter.state()[2] - horn).abs() > 0.5 * play);
    assert!((filter.plate_angle() - plate).abs() < 1e-3);
    // Far back: the plate leads the horn by the play.
    settle(&mut filter, 0.0);
    assert!((filter.plate_angle() - (filter.state()[2] + play)).abs() < 1e-3);
    // No backlash in the model: the plate is the horn.
    let mut plain = AxisFilter::new(
        AxisModel::default().discretise(T, Discretisation::ZeroOrderHold),
        FilterTuning::default(),
        0.1,
        2,
    );
    settle(&mut plain, 0.05);
    assert_eq!(plain.plate_angle(), plain.state()[2]);
}

/// A ball that bounces off a wall (its velocity reversed in an instant, which the model does
/// not know) leaves the filter's gate; the filter finds it again within a few ticks instead of
/// gating it for ever.
#[test]
fn the_filter_finds_a_ball_again_after_it_bounced_off_a_wall() {
    use labyrinth::estimation::MeasurementOutcome;
    let model = AxisModel::default().discretise(T, Discretisation::ZeroOrderHold);
    let tuning = FilterTuning::default();
    let mut rng = SplitMix64::new(3);
    let (mut y, mut v) = (0.0, 0.2);
    let mut filter = AxisFilter::new(model, tuning, y, 2);
    let mut outcomes = Vec::new();
    let mut error_after = Vec::new();
    for k in 0..150 {
        filter.predict(0.0);
        y += v * T;
        if k == 50 {
            // The wall: back at 70 % of the speed.
            v *= -0.7;
        }
        let z = y + tuning.measurement_sigma * rng.gauss();
        let outcome = filter.update(z, filter.tick());
        if k > 50 {
            outcomes.push(outcome);
            error_after.push((filter.state()[0] - y).abs());
        }
    }
    assert!(
        outcomes.contains(&MeasurementOutcome::Gated),
        "the bounce must leave the gate: {outcomes:?}"
    );
    assert!(outcomes.contains(&MeasurementOutcome::Reacquired));
    let worst_late = error_after[20..].iter().cloned().fold(0.0, f64::max);
    assert!(
        worst_late < 0.002,
        "0.4 s after the bounce the estimate is {worst_late} m off"
    );
    assert!(!filter.is_stale());
}

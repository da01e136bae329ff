//! Unit tests of the controller as a whole (no simulator, no DDS).

use super::*;
use hoppy_description::{FilteredDerivative, HoppyParams};

const MS: u64 = 1_000_000;

fn model() -> Arc<HoppyModel> {
    Arc::new(HoppyModel::packaged().expect("packaged model"))
}

fn controller(p: HoppingParams) -> HoppingController {
    let mut c = HoppingController::new(model(), p).expect("valid params");
    c.start();
    c
}

/// A sample at the nominal posture (plus `dq` offsets), gantry measured, leg velocities given.
fn sample(k: u64, contact: bool) -> ControllerInput {
    ControllerInput {
        t_ns: k * MS,
        q_gantry: Some([-0.001 * k as f64, 0.0]),
        q_leg: [1.0 + 0.0005 * k as f64, -1.8],
        dq_gantry: Some([-1.8, 0.0]),
        dq_leg: Some([0.5, -0.2]),
        in_contact: contact,
    }
}

fn motors() -> [hoppy_description::Motor; 2] {
    let p = HoppyParams::packaged().expect("params");
    [p.motor(Actuator::Hip), p.motor(Actuator::Knee)]
}

#[test]
fn idle_until_started_and_after_stop() {
    let mut c = HoppingController::new(model(), HoppingParams::default()).expect("params");
    let out = c.process(&sample(0, true)).expect("idle accepts anything");
    assert_eq!(out.volts, [0.0; 2]);
    assert_eq!(out.phase, ControlPhase::Idle);
    c.start();
    let out = c.process(&sample(1, false)).expect("sample");
    assert_eq!(out.phase, ControlPhase::Flight);
    assert!(out.volts.iter().any(|v| *v != 0.0));
    let stopped = c.stop();
    assert_eq!(stopped.volts, [0.0; 2]);
    assert_eq!(c.process(&sample(2, false)).expect("idle").volts, [0.0; 2]);
}

#[test]
fn touchdown_and_liftoff_drive_the_phase_and_count_hops() {
    let p = HoppingParams::default();
    let mut c = controller(p.clone());
    assert_eq!(
        c.process(&sample(0, false)).expect("s").phase,
        ControlPhase::Flight
    );
    let td = c.process(&sample(1, true)).expect("s");
    assert_eq!(td.phase, ControlPhase::Stance);
    assert_eq!(td.transition, Some(Transition::Touchdown { rearm: false }));
    // The stance runs its profile while the switch stays closed ...
    let stance_ms = (p.stance_time * 1e3) as u64;
    for k in 2..stance_ms {
        assert_eq!(
            c.process(&sample(k, true)).expect("s").phase,
            ControlPhase::Stance
        );
    }
    // ... and the timer ends it.
    let lo = c.process(&sample(1 + stance_ms, true)).expect("s");
    assert_eq!(
        lo.transition,
        Some(Transition::Liftoff {
            cause: LiftoffCause::Timer
        })
    );
    assert_eq!(lo.hops, 1);
    assert_eq!(c.hops(), 1);
}

#[test]
fn blend_ramps_from_the_last_flight_torque_to_the_stance_torque() {
    // Small forces, so that nothing saturates and the blend is visible exactly.
    let base = HoppingParams {
        vertical_peak: 5.0,
        horizontal_peak_per_speed: 0.0,
        kp_flight: 20.0,
        kd_flight: 1.0,
        speed_command: 0.0,
        ..HoppingParams::default()
    };
    let blended = HoppingParams {
        blend_time: 0.01,
        ..base.clone()
    };
    let instant = HoppingParams {
        blend_time: 0.0,
        ..base
    };
    let mut a = controller(blended);
    let mut b = controller(instant);
    let mut last_flight = [0.0; 2];
    for k in 0..20 {
        let out = a.process(&sample(k, false)).expect("s");
        b.process(&sample(k, false)).expect("s");
        last_flight = out.torque;
    }
    for (k, weight) in [(20u64, 0.0), (22, 0.2), (25, 0.5), (30, 1.0), (35, 1.0)] {
        let ta = a.process(&sample(k, true)).expect("s").torque;
        let tb = b.process(&sample(k, true)).expect("s").torque;
        for j in 0..2 {
            let expected = weight * tb[j] + (1.0 - weight) * last_flight[j];
            assert!(
                (ta[j] - expected).abs() < 1e-9,
                "k {k} joint {j}: {} vs {expected}",
                ta[j]
            );
        }
    }
}

#[test]
fn missing_velocities_come_from_the_filtered_derivative() {
    let p = HoppingParams::default();
    let mut without = controller(p.clone());
    let mut with = controller(p.clone());
    let mut filters =
        [FilteredDerivative::new(p.velocity_filter_cutoff, p.period, Discretization::Tustin)
            .expect("filter"); 4];
    for k in 0..200u64 {
        let t = k as f64 * 1e-3;
        let q = [
            -0.8 * t,
            0.01 * (9.0 * t).sin(),
            1.0 + 0.3 * (7.0 * t).sin(),
            -1.8,
        ];
        let contact = (60..140).contains(&k);
        let dq: Vec<f64> = (0..4).map(|i| filters[i].update(q[i])).collect();
        let bare = ControllerInput {
            t_ns: k * MS,
            q_gantry: Some([q[0], q[1]]),
            q_leg: [q[2], q[3]],
            dq_gantry: None,
            dq_leg: None,
            in_contact: contact,
        };
        let given = ControllerInput {
            dq_gantry: Some([dq[0], dq[1]]),
            dq_leg: Some([dq[2], dq[3]]),
            ..bare
        };
        let a = without.process(&bare).expect("s");
        let b = with.process(&given).expect("s");
        assert_eq!(a, b, "sample {k}");
    }
}

#[test]
fn filter_cutoff_sets_the_velocity_estimate_bandwidth() {
    // A sine at the cut-off comes out at -3 dB: the controller's own velocity estimate uses the
    // parameter (the filter itself is tested in hoppy_description).
    let cutoff = 60.0;
    let f = FilteredDerivative::new(cutoff, 1e-3, Discretization::Tustin).expect("filter");
    let (gain, _) = f.frequency_response(cutoff);
    assert!(
        (gain / cutoff - std::f64::consts::FRAC_1_SQRT_2).abs() < 0.02,
        "{gain}"
    );
    let mut c = controller(HoppingParams {
        velocity_filter_cutoff: 5.0,
        ..HoppingParams::default()
    });
    // A new cut-off is accepted live; an invalid one is not.
    let mut p = c.params().clone();
    p.velocity_filter_cutoff = 120.0;
    c.set_params(p).expect("valid cut-off");
    let mut p = c.params().clone();
    p.velocity_filter_cutoff = 0.0;
    assert!(c.set_params(p).is_err());
    assert_eq!(c.params().velocity_filter_cutoff, 120.0);
}

#[test]
fn voltages_stay_within_the_supply_and_follow_the_voltage_map() {
    let m = motors();
    for comp in [false, true] {
        let mut c = controller(HoppingParams {
            vertical_peak: 300.0,
            stance_time: 0.15,
            back_emf_compensation: comp,
            ..HoppingParams::default()
        });
        for k in 0..300u64 {
            let input = sample(k, (50..200).contains(&k));
            let out = c.process(&input).expect("s");
            let w = input.dq_leg.expect("given");
            for j in 0..2 {
                assert!(out.volts[j].abs() <= m[j].max_voltage + 1e-12);
                // The volts are the voltage map of the reported torque.
                let v = m[j].volts_for_torque(out.torque[j], w[j], comp);
                assert!((out.volts[j] - v).abs() < 1e-12);
                // And the torque is one the motor can follow at this speed.
                let (lo, hi) = actuation::torque_bounds(&m[j], w[j], comp);
                assert!(out.torque[j] >= lo - 1e-12 && out.torque[j] <= hi + 1e-12);
            }
            if out.phase == ControlPhase::Stance && k > 80 && k < 140 {
                // 300 N does not fit: the force is scaled down, not clipped per joint.
                assert!(out.force_scale < 1.0, "k {k}: {}", out.force_scale);
            }
        }
    }
}

#[test]
fn back_emf_compensation_adds_kv_n_w() {
    let m = motors();
    let p = HoppingParams {
        vertical_peak: 1.0,
        kp_flight: 10.0,
        kd_flight: 0.0,
        ..HoppingParams::default()
    };
    let mut plain = controller(p.clone());
    let mut comp = controller(HoppingParams {
        back_emf_compensation: true,
        ..p
    });
    for k in 0..5u64 {
        let input = sample(k, false);
        let a = plain.process(&input).expect("s");
        let b = comp.process(&input).expect("s");
        let w = input.dq_leg.expect("given");
        for j in 0..2 {
            assert!(
                (a.torque[j] - b.torque[j]).abs() < 1e-12,
                "small torques: same"
            );
            let emf = m[j].back_emf_constant * m[j].gear_ratio * w[j];
            assert!((b.volts[j] - a.volts[j] - emf).abs() < 1e-9);
        }
    }
}

#[test]
fn non_finite_or_stale_input_is_rejected_and_changes_nothing() {
    let mut a = controller(HoppingParams::default());
    let mut b = controller(HoppingParams::default());
    for k in 0..10 {
        a.process(&sample(k, false)).expect("s");
        b.process(&sample(k, false)).expect("s");
    }
    let mut bad = sample(10, true);
    bad.q_leg[1] = f64::NAN;
    assert!(matches!(
        a.process(&bad),
        Err(ControlError::BadInput { .. })
    ));
    let mut bad = sample(10, true);
    bad.dq_gantry = Some([f64::INFINITY, 0.0]);
    assert!(matches!(
        a.process(&bad),
        Err(ControlError::BadInput { .. })
    ));
    // A repeated or older stamp.
    assert!(matches!(
        a.process(&sample(9, true)),
        Err(ControlError::BadInput { .. })
    ));
    assert!(matches!(
        a.process(&sample(8, true)),
        Err(ControlError::BadInput { .. })
    ));
    // The rejected samples left no trace: both controllers agree from here on.
    for k in 10..100 {
        let s = sample(k, (20..60).contains(&k));
        assert_eq!(
            a.process(&s).expect("s"),
            b.process(&s).expect("s"),
            "k {k}"
        );
    }
}

#[test]
fn invalid_parameters_are_rejected_with_the_field_name() {
    assert!(matches!(
        HoppingController::new(
            model(),
            HoppingParams {
                kp_flight: -1.0,
                ..HoppingParams::default()
            }
        ),
        Err(ControlError::BadParameter {
            name: "kp_flight",
            ..
        })
    ));
    let mut c = controller(HoppingParams::default());
    let before = c.params().clone();
    let bad = HoppingParams {
        stance_time: f64::NAN,
        ..before.clone()
    };
    match c.set_params(bad) {
        Err(ControlError::BadParameter { name, .. }) => assert_eq!(name, "stance_time"),
        other => panic!("{other:?}"),
    }
    assert_eq!(c.params(), &before);
}

#[test]
fn speed_command_is_set_live_and_ramped() {
    let p = HoppingParams {
        speed_command: 0.0,
        speed_ramp: 2.0,
        ..HoppingParams::default()
    };
    let mut c = controller(p);
    c.process(&sample(0, false)).expect("s");
    c.set_speed_command(1.0).expect("in range");
    assert_eq!(c.params().speed_command, 1.0);
    // 2 m/s^2 at 1 kHz: 2 mm/s per sample.
    let mut out = c.process(&sample(1, false)).expect("s");
    assert!((out.speed_reference - 0.002).abs() < 1e-12);
    for k in 2..=100 {
        out = c.process(&sample(k, false)).expect("s");
    }
    assert!(
        (out.speed_reference - 0.2).abs() < 1e-9,
        "{}",
        out.speed_reference
    );
    for k in 101..=600 {
        out = c.process(&sample(k, false)).expect("s");
    }
    assert_eq!(out.speed_reference, 1.0);
    // Rejected commands change nothing.
    assert!(c.set_speed_command(f64::NAN).is_err());
    assert!(c.set_speed_command(10.0).is_err());
    assert_eq!(c.params().speed_command, 1.0);
    // A faster command moves the horizontal peak's feed-forward at once with the reference.
    let before = c.process(&sample(601, false)).expect("s").horizontal_peak;
    c.set_speed_command(0.5).expect("in range");
    let mut after = before;
    for k in 602..=900 {
        after = c.process(&sample(k, false)).expect("s").horizontal_peak;
    }
    let expected = c.params().horizontal_peak_per_speed * -0.5;
    assert!(
        (after - before - expected).abs() < 1e-9,
        "{before} -> {after}"
    );
}

#[test]
fn stance_without_gantry_estimates_speed_from_the_foot_under_the_hip() {
    let p = HoppingParams::default();
    let mut c = controller(p.clone());
    let model = model();
    // A stance during which the hip moves forward over a planted foot: the foot goes from
    // 5 cm ahead to 5 cm behind in 0.1 s (1 m/s), seen through the leg joints only.
    let ik = |y: f64| {
        let mut q = Vector4::new(0.0, 0.0, 1.0, -1.8);
        for _ in 0..50 {
            let e = Vector2::new(y, -0.19) - model.foot_in_hip(&q);
            let d = model
                .foot_jacobian_in_hip(&q)
                .try_inverse()
                .expect("regular")
                * e;
            q[2] += d[0];
            q[3] += d[1];
        }
        [q[2], q[3]]
    };
    let input = |k: u64, contact: bool| {
        let s = (k.saturating_sub(10) as f64 * 1e-3 / 0.1).clamp(0.0, 1.0);
        let y = FORWARD_Y * 0.05 * (1.0 - 2.0 * s);
        ControllerInput {
            t_ns: k * MS,
            q_gantry: None,
            q_leg: ik(y),
            dq_gantry: None,
            dq_leg: None,
            in_contact: contact,
        }
    };
    for k in 0..10 {
        c.process(&input(k, false)).expect("s");
    }
    let mut out = c.process(&input(10, true)).expect("s");
    assert_eq!(out.phase, ControlPhase::Stance);
    for k in 11..=110 {
        out = c.process(&input(k, k < 110)).expect("s");
    }
    assert!(
        matches!(out.transition, Some(Transition::Liftoff { .. })),
        "{:?}",
        out.transition
    );
    assert!(
        (out.speed_estimate - p.stance_speed_ratio).abs() < 0.02,
        "{}",
        out.speed_estimate
    );
}

/// Feeds `sample(k, contact)` for `k` in `from..to`; the last output.
fn feed(c: &mut HoppingController, from: u64, to: u64, contact: bool) -> ControllerOutput {
    (from..to)
        .map(|k| c.process(&sample(k, contact)).expect("sample"))
        .last()
        .expect("at least one sample")
}

/// Two hops from rest (`sample`'s gantry motion) after 100 ms flights, the stances ending on
/// their 100 ms timer: the output at the end of hop 2, the first with a speed estimate.
fn through_the_first_measured_hop(c: &mut HoppingController) -> ControllerOutput {
    feed(c, 0, 100, false);
    feed(c, 100, 201, true);
    feed(c, 201, 300, false);
    feed(c, 300, 401, true)
}

/// Three hops from rest (`sample`'s gantry motion): two after 100 ms flights, then one after
/// a 35 ms flight (longer than `min_flight_time`, shorter than `regulator_min_flight`); the
/// stances end on their 100 ms timer. The horizontal peaks after hops 2 and 3.
fn peaks_after_a_short_flight(p: &HoppingParams) -> (f64, f64) {
    let mut c = controller(p.clone());
    let hop2 = through_the_first_measured_hop(&mut c);
    assert_eq!(hop2.hops, 2);
    feed(&mut c, 401, 436, false);
    let hop3 = feed(&mut c, 436, 537, true);
    assert_eq!(hop3.hops, 3);
    (hop2.horizontal_peak, hop3.horizontal_peak)
}

#[test]
fn the_speed_regulator_counts_only_hops_that_flew() {
    // Regression (a lost gait): after a stance with almost no flight before it, the integral
    // is released instead of winding up on the speed the stumbling robot makes.
    let p = HoppingParams {
        speed_ramp: 20.0,
        ..HoppingParams::default()
    };
    let ff = SpeedRegulator::feed_forward(&p, p.speed_command);
    // Hop 2 gives the first speed estimate (not the reference): the integral moves. Hop 3
    // followed a short flight: released, the feed-forward remains.
    let (hop2, hop3) = peaks_after_a_short_flight(&p);
    assert!((hop2 - ff).abs() > 0.1, "{hop2} vs feed-forward {ff}");
    assert!((hop3 - ff).abs() < 1e-12, "{hop3} vs feed-forward {ff}");
    // With regulator_min_flight at 0 hop 3 counts: the integral moves further.
    let (hop2, hop3) = peaks_after_a_short_flight(&HoppingParams {
        regulator_min_flight: 0.0,
        ..p
    });
    assert!((hop3 - ff).abs() > (hop2 - ff).abs(), "{hop2} then {hop3}");
}

#[test]
fn a_straight_leg_in_flight_is_bent_at_the_knee() {
    // A straight knee (foot at full reach, beyond max_leg_length): the foot PD's force runs
    // along the leg and hardly turns the knee; the knee drive bends it towards q_stance[1].
    let straight = |k: u64| ControllerInput {
        q_leg: [0.3, 0.0],
        dq_leg: Some([0.0, 0.0]),
        ..sample(k, false)
    };
    let m = model();
    assert!(m.foot_in_hip(&Vector4::new(0.0, 0.0, 0.3, 0.0)).norm() >= 0.245);
    let knee_torque = |p: HoppingParams| {
        let mut c = controller(p);
        c.process(&straight(0)).expect("sample");
        c.process(&straight(1)).expect("sample").torque[1]
    };
    let on = knee_torque(HoppingParams::default());
    let off = knee_torque(HoppingParams {
        unfold_stiffness: 0.0,
        unfold_damping: 0.0,
        ..HoppingParams::default()
    });
    let p = HoppingParams::default();
    // Towards the bent knee (q_stance[1] = -pi/2 < 0): the drive adds k (q_stance - q) < 0,
    // up to the motor's limit.
    assert!(on < off - 0.1, "with the drive {on} N m, without {off} N m");
    assert!((on - off) >= p.unfold_stiffness * p.q_stance[1] - 1e-9);
}

/// A fresh controller's output at the end of hop 2 (`through_the_first_measured_hop`).
fn after_the_first_measured_hop(p: &HoppingParams) -> ControllerOutput {
    through_the_first_measured_hop(&mut controller(p.clone()))
}

#[test]
fn a_hop_far_slower_than_the_reference_restarts_the_ramp_from_its_speed() {
    // The reference ramps at 2 m/s^2 towards a 2.5 m/s command; the gantry says the robot
    // makes much less.
    let p = HoppingParams {
        speed_command: 2.5,
        speed_ramp: 2.0,
        ..HoppingParams::default()
    };
    let off = after_the_first_measured_hop(&p);
    assert_eq!(off.hops, 2);
    let v = off.speed_estimate;
    // 2 m/s^2 over 401 samples of 1 ms, no reset: well above the hop's speed.
    assert!(
        (off.speed_reference - 0.802).abs() < 1e-9,
        "{}",
        off.speed_reference
    );
    assert!(v > 0.1 && off.speed_reference - v > 0.2, "estimate {v}");
    let on = after_the_first_measured_hop(&HoppingParams {
        speed_reset_error: 0.2,
        ..p.clone()
    });
    // Reset to the measured speed at liftoff, then ramping again at 2 m/s^2 (a few samples).
    assert!(
        on.speed_reference >= v && on.speed_reference < v + 0.05,
        "reference {} for a hop at {v}",
        on.speed_reference
    );
    // A hop within the band leaves the reference alone.
    let wide = after_the_first_measured_hop(&HoppingParams {
        speed_reset_error: 2.9,
        ..p
    });
    assert_eq!(wide.speed_reference, off.speed_reference);
}

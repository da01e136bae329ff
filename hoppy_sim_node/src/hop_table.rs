//! The per-hop table: touchdown and liftoff times, apex height, speeds and peak normal force.

use nalgebra::Vector4;
use serde::{Deserialize, Serialize};

use crate::engine::{Event, Observer, StepView};
use crate::integrator::first_falling_crossing;
use crate::state::{Phase, SimState};
use hoppy_description::HoppyModel;

/// Column names of the hop table, in order (CSV header).
pub const HOP_COLUMNS: [&str; 8] = [
    "hop",
    "touchdown_s",
    "liftoff_s",
    "stance_s",
    "apex_hip_height_m",
    "liftoff_speed_mps",
    "touchdown_speed_mps",
    "peak_grf_z_n",
];

/// One hop: the flight ending at a touchdown and the stance that follows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HopRecord {
    /// Hop number, from 1 (the first is the drop from the start state).
    pub hop: u32,
    /// Touchdown time (s).
    pub touchdown_s: f64,
    /// Liftoff time (s); `None` if the run ended in this stance.
    pub liftoff_s: Option<f64>,
    /// Stance duration (s); `None` without liftoff.
    pub stance_s: Option<f64>,
    /// Highest z of the hip axis (frame 2 origin) in the flight ending at this touchdown (m).
    pub apex_hip_height_m: f64,
    /// Forward speed `dq1 * Rboom` at liftoff (m/s).
    pub liftoff_speed_mps: Option<f64>,
    /// Forward speed just after the impact map (m/s).
    pub touchdown_speed_mps: f64,
    /// Largest normal (z) contact force in this stance (N).
    pub peak_grf_z_n: f64,
}

impl HopRecord {
    /// The row as CSV fields (empty where a value is missing), in [`HOP_COLUMNS`] order.
    pub fn csv_fields(&self) -> [String; 8] {
        let opt = |v: Option<f64>| v.map(|x| format!("{x:.9}")).unwrap_or_default();
        [
            self.hop.to_string(),
            format!("{:.9}", self.touchdown_s),
            opt(self.liftoff_s),
            opt(self.stance_s),
            format!("{:.9}", self.apex_hip_height_m),
            opt(self.liftoff_speed_mps),
            format!("{:.9}", self.touchdown_speed_mps),
            format!("{:.6}", self.peak_grf_z_n),
        ]
    }
}

/// Observer that builds the hop table.
#[derive(Debug, Clone)]
pub struct HopTracker {
    boom_radius: f64,
    /// Samples of the normal force per stance step cut by an event, besides its end (peak
    /// search; whole steps use the integrator's stage evaluations).
    pub grf_samples: usize,
    apex: f64,
    lowest_hip: f64,
    current: Option<HopRecord>,
    /// Completed and in-progress hops, in order.
    pub hops: Vec<HopRecord>,
}

impl HopTracker {
    /// A tracker for a run that starts at `state`.
    pub fn new(model: &HoppyModel, state: &SimState) -> Self {
        let hip = model.hip_position(&state.q());
        Self {
            boom_radius: model.boom_radius(),
            grf_samples: 3,
            apex: hip.z,
            lowest_hip: hip.z,
            current: None,
            hops: Vec::new(),
        }
    }

    /// The table so far, including a stance in progress (without liftoff).
    pub fn table(&self) -> Vec<HopRecord> {
        let mut t = self.hops.clone();
        if let Some(c) = self.current {
            t.push(c);
        }
        t
    }

    /// The lowest height of the hip axis (frame 2 origin, world z) since the start, in m: a
    /// low value says that the robot fell. Reference mode has contact at the toe only, so a
    /// folded leg lets the hip sink through the floor, where the real robot's body would rest
    /// on the ground; physical mode's body contact stops the hip housing at the floor.
    pub fn lowest_hip_height(&self) -> f64 {
        self.lowest_hip
    }
}

/// Wraps a [`HopTracker`] with the model it needs to evaluate the hip.
pub struct HopObserver<'m> {
    /// The model.
    pub model: &'m HoppyModel,
    /// The tracker.
    pub tracker: &'m mut HopTracker,
}

impl Observer for HopObserver<'_> {
    fn on_step(&mut self, view: &mut StepView<'_>) {
        let t0 = view.step.t0;
        let t1 = view.t_stop;
        let model = self.model;
        let step = view.step;
        let at = |t: f64| {
            let y = step.eval(t);
            let q: Vector4<f64> = y.fixed_rows::<4>(0).into_owned();
            let dq: Vector4<f64> = y.fixed_rows::<4>(4).into_owned();
            model.hip_height_and_rate(&q, &dq)
        };
        let (z0, v0) = at(t0);
        let (z1, v1) = at(t1);
        let mut lowest = self.tracker.lowest_hip.min(z0).min(z1);
        // An interior minimum: the hip's vertical rate rises through zero.
        if v0 < 0.0 && v1 > 0.0 {
            if let Some(tm) = first_falling_crossing(|t| -at(t).1, t0, t1, -v0, 2, 1e-9) {
                lowest = lowest.min(at(tm).0);
            }
        }
        self.tracker.lowest_hip = lowest;
        match view.phase {
            Phase::Flight => {
                let mut apex = self.tracker.apex.max(z0).max(z1);
                // An interior maximum: the hip's vertical rate falls through zero.
                if v0 > 0.0 {
                    if let Some(ta) = first_falling_crossing(|t| at(t).1, t0, t1, v0, 2, 1e-12) {
                        apex = apex.max(at(ta).0);
                    }
                }
                self.tracker.apex = apex;
            }
            Phase::Stance { .. } => {
                // A whole step: the integrator's own stage evaluations cover it (four
                // interior points and its end), no extra evaluation of the dynamics. A step
                // cut by an event: sample its valid part.
                let peak = view.stage_peak_grf_z.unwrap_or_else(|| {
                    let n = self.tracker.grf_samples;
                    let mut peak = f64::NEG_INFINITY;
                    for i in 1..=n + 1 {
                        // The last sample is the step's end exactly (the engine has it already).
                        let t = if i == n + 1 {
                            t1
                        } else {
                            t0 + (t1 - t0) * i as f64 / (n + 1) as f64
                        };
                        let (_, ev) = (view.eval)(t);
                        if let Some(f) = ev.grf {
                            peak = peak.max(f[1]);
                        }
                    }
                    peak
                });
                if let Some(c) = self.tracker.current.as_mut() {
                    c.peak_grf_z_n = c.peak_grf_z_n.max(peak);
                }
            }
        }
    }

    fn on_event(&mut self, event: &Event, state: &SimState) {
        let tr = &mut *self.tracker;
        match *event {
            Event::Touchdown {
                t, hop, dq1_after, ..
            } => {
                let hip = self.model.hip_position(&state.q());
                tr.apex = tr.apex.max(hip.z);
                tr.current = Some(HopRecord {
                    hop,
                    touchdown_s: t,
                    liftoff_s: None,
                    stance_s: None,
                    apex_hip_height_m: tr.apex,
                    liftoff_speed_mps: None,
                    touchdown_speed_mps: dq1_after * tr.boom_radius,
                    peak_grf_z_n: f64::NEG_INFINITY,
                });
            }
            Event::Liftoff { t, dq1, .. } => {
                if let Some(mut c) = tr.current.take() {
                    c.liftoff_s = Some(t);
                    c.stance_s = Some(t - c.touchdown_s);
                    c.liftoff_speed_mps = Some(dq1 * tr.boom_radius);
                    if !c.peak_grf_z_n.is_finite() {
                        c.peak_grf_z_n = 0.0;
                    }
                    tr.hops.push(c);
                }
                tr.apex = self.model.hip_position(&state.q()).z;
            }
            Event::Kick { .. } => {}
        }
    }
}

/// Observer collecting the period's events and the hop table, and passing everything on.
pub(crate) struct HopRecorder<'m, 'x> {
    pub(crate) hops: HopObserver<'m>,
    pub(crate) events: Vec<Event>,
    pub(crate) extra: &'x mut dyn Observer,
}

impl Observer for HopRecorder<'_, '_> {
    fn on_step(&mut self, view: &mut StepView<'_>) {
        self.hops.on_step(view);
        self.extra.on_step(view);
    }
    fn on_event(&mut self, event: &Event, state: &SimState) {
        self.events.push(*event);
        self.hops.on_event(event, state);
        self.extra.on_event(event, state);
    }
}

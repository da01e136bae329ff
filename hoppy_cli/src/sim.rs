//! `hoppy sim`: a headless run of the simulator (no ROS), printing the per-hop table.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use hoppy_controller_node::{
    ControllerInput, HoppingController, HoppingParams, ReferenceController, ReferenceGains,
};
use hoppy_description::{HoppyModel, StepTerms};
use hoppy_sim_node::closed_loop;
use hoppy_sim_node::integrator::Tolerances;
use hoppy_sim_node::state::StateVector;
use hoppy_sim_node::{
    Command, Engine, Event, FidelityMode, HopObserver, HopTracker, Kick, Measurement, Observer,
    Phase, Scenario, SensorModel, SensorParams, SimParams, SimState, StepView, Stepper,
};

use crate::output::{self, Format, Summary};

/// Which controller drives the simulated robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerKind {
    /// The original simulator's controller, evaluated continuously inside the dynamics.
    Reference,
    /// The paper's hardware controller at 1 kHz with held commands (voltages).
    Hopping,
}

/// Arguments of `hoppy sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// Number of hops to simulate (a hop ends at its liftoff).
    #[arg(long, default_value_t = 15, value_parser = clap::value_parser!(u32).range(1..))]
    pub hops: u32,
    /// Stop at this simulated time (s) at the latest (default: 2 s per hop).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Controller.
    #[arg(long, value_enum, default_value = "reference")]
    pub controller: ControllerKind,
    /// Fidelity mode: `reference` (as the original simulator) or `physical`.
    #[arg(long, default_value = "reference")]
    pub mode: FidelityMode,
    /// Output format of the hop table.
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
    /// Write the trajectory (state, commands, contact forces) to this CSV file.
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// Sample rate of the trajectory file (Hz).
    #[arg(long, default_value_t = 1000.0)]
    pub sample_rate: f64,
    /// Relative integration tolerance.
    #[arg(long, default_value_t = 1e-8)]
    pub rtol: f64,
    /// Absolute integration tolerance.
    #[arg(long, default_value_t = 1e-10)]
    pub atol: f64,
    /// Scenario file (YAML: q0, dq0, terrain.obstacles, kicks, stop).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// A kick on the hip, `T:FX,FY,FZ[:DURATION]` (N over DURATION s, or an impulse in N s
    /// without DURATION). Repeatable.
    #[arg(long = "kick", value_name = "T:FX,FY,FZ[:DUR]")]
    pub kicks: Vec<String>,
    /// Commanded forward speed for the hopping controller (m/s; negative: backwards).
    #[arg(long, allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// Hopping controller parameters: a ROS 2 parameter file (as the node takes with
    /// `--params-file`, e.g. `hoppy_controller_node/config/high_speed.yaml`), or YAML of its
    /// fields.
    #[arg(long)]
    pub controller_params: Option<PathBuf>,
    /// URDF to load instead of the packaged one.
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Control period of the hopping controller (s).
    #[arg(long, default_value_t = 1e-3)]
    pub period: f64,
}

fn parse_kick(s: &str) -> Result<Kick> {
    let parts: Vec<&str> = s.split(':').collect();
    let bad = || format!("bad --kick `{s}`: expected T:FX,FY,FZ[:DURATION]");
    if !(2..=3).contains(&parts.len()) {
        bail!(bad());
    }
    let t: f64 = parts[0].trim().parse().with_context(bad)?;
    let f: Vec<f64> = parts[1]
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(bad)?;
    let [fx, fy, fz] = f[..] else {
        bail!(bad());
    };
    let duration = match parts.get(2) {
        Some(d) => d.trim().parse().with_context(bad)?,
        None => 0.0,
    };
    Ok(Kick {
        t,
        duration,
        force: [fx, fy, fz],
    })
}

/// Loads the model (packaged or from a URDF path).
pub fn load_model(urdf: Option<&PathBuf>) -> Result<Arc<HoppyModel>> {
    let model = match urdf {
        None => HoppyModel::packaged().context("loading the packaged HOPPY model")?,
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("reading URDF {}", p.display()))?;
            HoppyModel::from_urdf_str(&text, hoppy_description::HoppyParams::packaged()?)
                .with_context(|| format!("loading URDF {}", p.display()))?
        }
    };
    Ok(Arc::new(model))
}

/// Builds the scenario from a file and the command-line overrides.
pub fn build_scenario(
    file: Option<&PathBuf>,
    kicks: &[String],
    hops: u32,
    duration: Option<f64>,
) -> Result<Scenario> {
    let mut scenario = match file {
        None => Scenario::default(),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("reading scenario {}", p.display()))?;
            serde_yaml::from_str(&text)
                .with_context(|| format!("parsing scenario {}", p.display()))?
        }
    };
    for k in kicks {
        scenario.kicks.push(parse_kick(k)?);
    }
    scenario.stop.hops = Some(hops);
    if duration.is_some() {
        scenario.stop.duration = duration;
    }
    scenario.validate().context("invalid scenario")?;
    Ok(scenario)
}

/// Writes sampled trajectory rows.
struct TrajectoryWriter<W: Write> {
    out: W,
    dt: f64,
    next: f64,
    error: Option<std::io::Error>,
}

const TRAJECTORY_HEADER: &str = "t,in_contact,q_boom_yaw,q_boom_pitch,q_hip,q_knee,\
dq_boom_yaw,dq_boom_pitch,dq_hip,dq_knee,tau_hip,tau_knee,volts_hip,volts_knee,\
current_hip,current_knee,grf_y,grf_z";

impl<W: Write> Observer for TrajectoryWriter<W> {
    fn on_step(&mut self, view: &mut StepView<'_>) {
        while self.next <= view.t_stop && self.error.is_none() {
            let t = self.next;
            let (y, ev) = (view.eval)(t);
            let grf = ev.grf.unwrap_or_default();
            let a = ev.actuators;
            let r = writeln!(
                self.out,
                "{t:.6},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                u8::from(view.phase.in_contact()),
                y[0],
                y[1],
                y[2],
                y[3],
                y[4],
                y[5],
                y[6],
                y[7],
                a.torque[0],
                a.torque[1],
                a.volts[0],
                a.volts[1],
                a.current[0],
                a.current[1],
                grf[0],
                grf[1]
            );
            if let Err(e) = r {
                self.error = Some(e);
            }
            self.next += self.dt;
        }
    }
    fn on_event(&mut self, _: &Event, _: &SimState) {}
}

/// Progress on stderr for runs longer than a second, when stderr is a terminal.
struct Progress {
    start: Instant,
    t_end: f64,
    last_draw: Instant,
    enabled: bool,
    drawn: bool,
    hops: u32,
}

impl Progress {
    fn new(t_end: f64) -> Self {
        let now = Instant::now();
        Self {
            start: now,
            t_end,
            last_draw: now,
            enabled: std::io::stderr().is_terminal(),
            drawn: false,
            hops: 0,
        }
    }
    fn update(&mut self, t: f64) {
        let hops = self.hops;
        if !self.enabled || self.start.elapsed().as_secs_f64() < 1.0 {
            return;
        }
        if self.last_draw.elapsed().as_millis() < 100 {
            return;
        }
        self.last_draw = Instant::now();
        let frac = (t / self.t_end).clamp(0.0, 1.0);
        let width = 30;
        let filled = (frac * width as f64) as usize;
        eprint!(
            "\r[{}{}] t = {t:.2} s, {hops} hops",
            "#".repeat(filled),
            "-".repeat(width - filled)
        );
        self.drawn = true;
    }
    fn finish(&self) {
        if self.drawn {
            eprintln!();
        }
    }
}

impl Observer for Progress {
    fn on_step(&mut self, view: &mut StepView<'_>) {
        self.update(view.t_stop);
    }
    fn on_event(&mut self, e: &Event, _: &SimState) {
        if matches!(e, Event::Liftoff { .. }) {
            self.hops += 1;
        }
    }
}

/// Forward distance along the boom at every liftoff, for the summary's steady speed.
struct LiftoffLog {
    boom_radius: f64,
    points: Vec<(f64, f64)>,
}

impl Observer for LiftoffLog {
    fn on_step(&mut self, _: &mut StepView<'_>) {}
    fn on_event(&mut self, e: &Event, state: &SimState) {
        if matches!(e, Event::Liftoff { .. }) {
            // The boom yaw decreases as HOPPY hops forward.
            self.points
                .push((state.t, -state.q()[0] * self.boom_radius));
        }
    }
}

/// The hopping controller's parameters from a ROS 2 parameter file: the defaults with what
/// the file sets for the controller node (`/hoppy_controller`, or a pattern matching it).
pub fn controller_params_from_ros_file(path: &std::path::Path) -> Result<HoppingParams> {
    let file = hoppy_ros::params_file::ParamsFile::load(path)?;
    controller_params_in(&file, path)
}

fn controller_params_in(
    file: &hoppy_ros::params_file::ParamsFile,
    path: &std::path::Path,
) -> Result<HoppingParams> {
    HoppingParams::default()
        .with_params_file(file)
        .with_context(|| format!("controller parameters in {}", path.display()))
}

/// `hoppy sim`.
pub fn run(args: SimArgs) -> Result<()> {
    if !(args.sample_rate.is_finite() && args.sample_rate > 0.0) {
        bail!("--sample-rate must be positive, got {}", args.sample_rate);
    }
    let model = load_model(args.urdf.as_ref())?;
    let scenario = build_scenario(
        args.scenario.as_ref(),
        &args.kicks,
        args.hops,
        args.duration,
    )?;
    let params = SimParams {
        mode: args.mode,
        tolerances: Tolerances {
            rtol: args.rtol,
            atol: args.atol,
        },
        ..SimParams::default()
    };
    let mut engine = Engine::new(model.clone(), params, scenario).context("invalid settings")?;
    let t_end = engine.scenario().stop.end_time();
    let mut traj = match &args.trajectory {
        Some(p) => {
            let f = std::fs::File::create(p)
                .with_context(|| format!("creating trajectory file {}", p.display()))?;
            let mut w = std::io::BufWriter::new(f);
            writeln!(w, "{TRAJECTORY_HEADER}")?;
            Some(TrajectoryWriter {
                out: w,
                dt: 1.0 / args.sample_rate,
                next: 0.0,
                error: None,
            })
        }
        None => None,
    };
    let mut progress = Progress::new(t_end);
    let mut liftoffs = LiftoffLog {
        boom_radius: model.boom_radius(),
        points: Vec::new(),
    };
    let mut no_traj = ();
    let traj_obs: &mut dyn Observer = match traj.as_mut() {
        Some(t) => t,
        None => &mut no_traj,
    };
    let wall = Instant::now();
    let (hops, final_state, lowest_hip) = match args.controller {
        ControllerKind::Reference => {
            if args.speed.is_some() || args.controller_params.is_some() {
                bail!("--speed and --controller-params apply to --controller hopping");
            }
            let ctrl = ReferenceController::new(&model, ReferenceGains::default());
            let mut law = move |t: f64, y: &StateVector, ph: &Phase, terms: &StepTerms| {
                let q = y.fixed_rows::<4>(0).into_owned();
                let dq = y.fixed_rows::<4>(4).into_owned();
                let td = match ph {
                    Phase::Stance { t_touchdown, .. } => Some(*t_touchdown),
                    Phase::Flight => None,
                };
                Command::Torque(ctrl.torque_with_foot(t, &q, &dq, td, &terms.foot_in_hip))
            };
            let mut state = engine.initial_state();
            let mut tracker = HopTracker::new(&model, &state);
            let mut hops_obs = HopObserver {
                model: &model,
                tracker: &mut tracker,
            };
            let mut observers = (
                &mut hops_obs,
                &mut (&mut liftoffs, &mut (&mut progress, traj_obs)),
            );
            engine.advance(&mut state, t_end, true, &mut law, &mut observers)?;
            (tracker.table(), state, tracker.lowest_hip_height())
        }
        ControllerKind::Hopping => {
            let mut hp: HoppingParams = match &args.controller_params {
                Some(p) => {
                    let text = std::fs::read_to_string(p).with_context(|| {
                        format!("reading controller parameters {}", p.display())
                    })?;
                    if text.contains("ros__parameters") {
                        // The text read above, not the file again.
                        let file =
                            hoppy_ros::params_file::ParamsFile::parse(&text).map_err(|reason| {
                                hoppy_ros::RosError::ParamsFile {
                                    path: p.clone(),
                                    reason,
                                }
                            })?;
                        controller_params_in(&file, p)?
                    } else {
                        serde_yaml::from_str(&text)
                            .with_context(|| format!("parsing {}", p.display()))?
                    }
                }
                None => HoppingParams::default(),
            };
            hp.period = args.period;
            if let Some(v) = args.speed {
                hp.speed_command = v;
            }
            let mut ctrl = HoppingController::new(model.clone(), hp)
                .context("invalid controller parameters")?;
            ctrl.start();
            let sensor_params = SensorParams {
                ideal: args.mode == FidelityMode::Reference,
                ..SensorParams::default()
            };
            let sensors = SensorModel::new(&model, sensor_params, args.period)?;
            let mut law = |m: &Measurement| -> Command {
                match ctrl.process(&controller_input(m)) {
                    Ok(out) => Command::Voltage(out.volts),
                    Err(_) => Command::ZERO,
                }
            };
            let period_ns = (args.period * 1e9).round() as u64;
            let mut stepper = Stepper::new(engine.clone(), sensors, period_ns)?;
            let mut observers = (&mut liftoffs, &mut (&mut progress, traj_obs));
            closed_loop::run(&mut stepper, t_end, &mut law, &mut observers)?;
            (
                stepper.hop_table(),
                stepper.state().clone(),
                stepper.lowest_hip_height(),
            )
        }
    };
    progress.finish();
    let elapsed = wall.elapsed().as_secs_f64();
    if let Some(t) = traj.as_mut() {
        if let Some(e) = t.error.take() {
            return Err(e).context("writing the trajectory file");
        }
        t.out.flush().context("writing the trajectory file")?;
    }
    let mut summary = Summary::from_run(&hops, &final_state, model.boom_radius(), elapsed);
    summary.steady_speed_mps = output::steady_speed(&liftoffs.points);
    summary.lowest_hip_height_m = lowest_hip;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    output::write_hops(&mut out, args.format, &hops, &summary)?;
    if let Some(w) = output::below_floor_warning(&summary) {
        eprintln!("{w}");
    }
    if hops.len() < args.hops as usize || hops.last().is_some_and(|h| h.liftoff_s.is_none()) {
        eprintln!(
            "hoppy: note: the run ended at t = {:.3} s after {} completed hops (asked for {})",
            final_state.t, final_state.liftoffs, args.hops
        );
    }
    Ok(())
}

/// The controller's view of a sensor reading (all four joints, with velocities).
pub fn controller_input(m: &Measurement) -> ControllerInput {
    ControllerInput {
        t_ns: (m.t * 1e9).round() as u64,
        q_gantry: Some([m.q[0], m.q[1]]),
        q_leg: [m.q[2], m.q[3]],
        dq_gantry: Some([m.dq[0], m.dq[1]]),
        dq_leg: Some([m.dq[2], m.dq[3]]),
        in_contact: m.in_contact,
    }
}

//! `hoppy fake-mcu`: a fake HOPPY microcontroller on a pseudo-terminal, with the simulator in
//! physical mode as its plant (motor model, quantised encoders, contact potentiometer).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::Args;
use hoppy_description::{Actuator, HoppyModel};
use hoppy_driver_node::fake_mcu::{FakeMcu, FirmwareConfig, Plant, PlantReading};
use hoppy_sim_node::{Command, Engine, FidelityMode, Scenario, SimParams, SimState};

/// Arguments of `hoppy fake-mcu`.
#[derive(Debug, Args)]
pub struct FakeMcuArgs {
    /// Also make this path a symlink to the pseudo-terminal.
    #[arg(long)]
    pub link: Option<PathBuf>,
    /// Exit at the end of standard input (default: keep running until stopped).
    #[arg(long)]
    pub exit_on_eof: bool,
    /// Scenario file for the simulated robot (YAML, as `hoppy sim --scenario`).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
}

/// The fake potentiometer: ADC counts with the foot unloaded, and per newton of normal force.
/// (A property of this fake sensor, not of the robot: it puts the driver's default 2000/1800
/// thresholds at about 5 N.)
const ADC_UNLOADED: f64 = 400.0;
const ADC_PER_NEWTON: f64 = 320.0;

/// The simulator in physical mode behind the fake firmware.
pub struct SimPlant {
    engine: Engine,
    state: SimState,
    model: Arc<HoppyModel>,
    held: Command,
}

impl SimPlant {
    /// A plant simulating `scenario` in physical mode.
    pub fn new(model: Arc<HoppyModel>, scenario: Scenario) -> Result<Self> {
        let params = SimParams {
            mode: FidelityMode::Physical,
            ..SimParams::default()
        };
        let mut scenario = scenario;
        scenario.stop.hops = None;
        let engine = Engine::new(model.clone(), params, scenario).context("simulator settings")?;
        let state = engine.initial_state();
        Ok(Self {
            engine,
            state,
            model,
            held: Command::ZERO,
        })
    }

    fn reading(&self) -> PlantReading {
        let plant = self.engine.plant();
        let ext = nalgebra::Vector3::from(self.engine.scenario().kick_force(self.state.t));
        let ev = plant.evaluate(&self.state.y, &self.state.phase, &self.held, &ext);
        let q = self.state.q();
        let enc = |a: Actuator, angle: f64| {
            let e = self.model.params().encoder(a);
            e.to_counts(angle)
                .clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
        };
        let force = ev.grf.map_or(0.0, |f| f[1].max(0.0));
        PlantReading {
            counts: [enc(Actuator::Hip, q[2]), enc(Actuator::Knee, q[3])],
            currents_a: ev.actuators.current,
            contact_adc: (ADC_UNLOADED + ADC_PER_NEWTON * force).clamp(0.0, 4095.0) as u16,
            contact_switch: self.state.phase.in_contact(),
        }
    }
}

impl Plant for SimPlant {
    fn step(&mut self, volts: [f64; 2], dt_s: f64) -> PlantReading {
        let cmd = Command::Voltage(volts);
        if dt_s > 0.0 {
            if let Err(e) = self.engine.step_period(&mut self.state, cmd, dt_s, &mut ()) {
                // Keep the fake firmware alive: restart the robot from its start state.
                tracing::error!(%e, "simulation failed; restarting from the start state");
                self.state = self.engine.initial_state();
            }
        }
        self.held = cmd;
        self.reading()
    }
}

/// `hoppy fake-mcu`.
pub fn run(args: FakeMcuArgs) -> Result<()> {
    let model = crate::sim::load_model(None)?;
    let scenario = crate::sim::build_scenario(args.scenario.as_ref(), &[], 1, None)?;
    let plant = SimPlant::new(model, scenario)?;
    let mcu = FakeMcu::open_with(
        args.link.as_deref(),
        Box::new(plant),
        FirmwareConfig::default(),
    )
    .context("opening the fake microcontroller")?;
    let stdin = std::io::stdin();
    hoppy_driver_node::fake_mcu::serve_cli(&mcu, stdin.lock(), std::io::stdout(), args.exit_on_eof)
        .context("fake microcontroller")?;
    Ok(())
}

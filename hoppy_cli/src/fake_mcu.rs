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
    /// Until the firmware first drives the motors, the robot is held at its start pose, as a
    /// student holds the leg on the calibration jig while the driver starts; left to fall
    /// unpowered it would fold up on the ground before any controller is running.
    released: bool,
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
            released: false,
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
        self.released |= volts != [0.0; 2];
        if dt_s > 0.0 && self.released {
            if let Err(e) = self.engine.step_period(&mut self.state, cmd, dt_s, &mut ()) {
                // Keep the fake firmware alive: restart the robot from its start state.
                tracing::error!(%e, "simulation failed; restarting from the start state");
                self.state = self.engine.initial_state();
            }
        }
        self.held = cmd;
        self.reading()
    }

    fn truth(&self) -> serde_json::Value {
        let q = self.state.q();
        let dq = self.state.dq();
        serde_json::json!({
            "t_s": self.state.t,
            "q_rad": [q[0], q[1], q[2], q[3]],
            "dq_rad_s": [dq[0], dq[1], dq[2], dq[3]],
            // Signed as the hop table's speeds: dq1 times the boom radius.
            "boom_speed_mps": dq[0] * self.model.boom_radius(),
            "in_contact": self.state.phase.in_contact(),
            "touchdowns": self.state.touchdowns,
            "liftoffs": self.state.liftoffs,
            "released": self.released,
        })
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

#[cfg(test)]
mod tests {
    use super::*;

    fn plant() -> SimPlant {
        let model = Arc::new(HoppyModel::packaged().expect("model"));
        SimPlant::new(model, Scenario::default()).expect("plant")
    }

    #[test]
    fn the_robot_is_held_at_its_start_pose_until_the_motors_are_driven() {
        let mut p = plant();
        let start = p.step([0.0; 2], 1e-3);
        for _ in 0..200 {
            assert_eq!(
                p.step([0.0; 2], 1e-3),
                start,
                "an unpowered robot must stay held"
            );
        }
        assert_eq!(p.truth()["released"], false);
        assert_eq!(p.truth()["t_s"], 0.0);
        // Driven, it falls and lands: the foot starts a few millimetres above the ground.
        let mut touched = false;
        for _ in 0..200 {
            touched |= p.step([-1.0, 2.0], 1e-3).contact_switch;
        }
        assert!(touched);
        let t = p.truth();
        assert_eq!(t["released"], true);
        assert!((t["t_s"].as_f64().unwrap_or(0.0) - 0.2).abs() < 1e-9, "{t}");
        assert_eq!(t["touchdowns"], 1);
    }

    #[test]
    fn the_contact_sensor_reads_the_normal_force() {
        let mut p = plant();
        let air = p.step([0.0; 2], 1e-3);
        assert_eq!(air.contact_adc, ADC_UNLOADED as u16);
        let mut loaded = air;
        for _ in 0..100 {
            loaded = p.step([-1.0, 2.0], 1e-3);
        }
        // The leg carries the robot's weight: far above the driver's 2000-count threshold.
        assert!(
            loaded.contact_switch && loaded.contact_adc > 3000,
            "{loaded:?}"
        );
    }
}

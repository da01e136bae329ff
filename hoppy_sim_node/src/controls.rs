//! Interactive controls of the running simulation, as ROS topics (used by `hoppy view`, and by
//! hand with `ros2 topic pub`):
//!
//! | topic | type | effect |
//! |---|---|---|
//! | `/sim/kick` | `geometry_msgs/msg/Vector3` | push the boom at the hip with this force (N, world x, y, z) for `kick_duration` s |
//! | `/sim/pause` | `std_msgs/msg/Bool` | `true` pauses stepping (no samples, the clock stops), `false` resumes |
//! | `/sim/reset` | `std_msgs/msg/Bool` | `true` puts the robot back at the scenario's start state (the clock keeps running); `false` is ignored |
//!
//! All three use the `DEFAULT` QoS (reliable, keep last 10). Commands are applied between two
//! steps, at the start of a period.

use std::time::{Duration, Instant};

use anyhow::Result;
use hoppy_ros::msgs::geometry_msgs::Vector3;
use hoppy_ros::msgs::std_msgs::Bool;
use hoppy_ros::{qos, Node, ParamDecl, Subscription};
use hoppy_sim_node::Stepper;

/// Largest kick force magnitude accepted (N); larger requests are refused with a warning.
const MAX_KICK_N: f64 = 500.0;
/// How often a paused loop looks at its topics and the shutdown flag.
const PAUSE_POLL: Duration = Duration::from_millis(5);

/// The subscriptions and the pause state.
pub struct SimControls {
    kick: Subscription<Vector3>,
    pause: Subscription<Bool>,
    reset: Subscription<Bool>,
    kick_duration: f64,
    paused: bool,
    /// Kicks applied, resets done (for the log).
    kicks: u64,
    resets: u64,
}

impl SimControls {
    /// Subscribes the control topics and declares `kick_duration` (s, default 0.1).
    pub fn new(node: &mut Node) -> Result<Self> {
        let kick_duration = node
            .declare_param(
                ParamDecl::new("kick_duration", 0.1)
                    .range(0.0, 5.0, 0.0)
                    .read_only()
                    .description("duration of a /sim/kick push (s; 0: an impulse of force N s)"),
            )?
            .get();
        Ok(Self {
            kick: node.subscription("/sim/kick", qos::DEFAULT)?,
            pause: node.subscription("/sim/pause", qos::DEFAULT)?,
            reset: node.subscription("/sim/reset", qos::DEFAULT)?,
            kick_duration,
            paused: false,
            kicks: 0,
            resets: 0,
        })
    }

    fn apply(&mut self, stepper: &mut Stepper) -> Result<()> {
        while let Some(p) = self.pause.take()? {
            if p.data != self.paused {
                tracing::info!(paused = p.data, "pause request");
            }
            self.paused = p.data;
        }
        while let Some(r) = self.reset.take()? {
            if r.data {
                stepper.reset();
                self.resets += 1;
                tracing::info!(resets = self.resets, t = stepper.state().t, "reset");
            }
        }
        while let Some(f) = self.kick.take()? {
            let force = [f.x, f.y, f.z];
            let norm = force.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !norm.is_finite() || norm > MAX_KICK_N {
                tracing::warn!(
                    ?force,
                    "refused kick: |force| must be finite and <= {MAX_KICK_N} N"
                );
                continue;
            }
            match stepper.kick(force, self.kick_duration) {
                Ok(()) => {
                    self.kicks += 1;
                    tracing::info!(?force, duration = self.kick_duration, "kick");
                }
                Err(e) => tracing::warn!(error = %e, "refused kick"),
            }
        }
        Ok(())
    }

    /// Resets done so far.
    pub fn resets(&self) -> u64 {
        self.resets
    }

    /// Applies pending kicks, resets and pause requests before a step; while paused, blocks
    /// (watching the topics and the shutdown flag). Returns how long it was paused, so that a
    /// wall-clock schedule can be shifted by that much.
    pub fn before_step(&mut self, node: &Node, stepper: &mut Stepper) -> Result<Duration> {
        self.apply(stepper)?;
        if !self.paused {
            return Ok(Duration::ZERO);
        }
        let start = Instant::now();
        while self.paused && !node.shutdown_requested() {
            std::thread::sleep(PAUSE_POLL);
            self.apply(stepper)?;
        }
        Ok(start.elapsed())
    }
}

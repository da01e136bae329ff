//! Replay: a recorded bag fed into the hub at a chosen rate, as if live (controls are off).

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use hoppy_bag::BagReader;

use crate::hub::Hub;
use crate::model::ViewModel;
use crate::page::{from_cdr, Feeder};
use crate::{Result, ViewError};

/// A bag opened for replay.
pub struct Replay {
    bag: BagReader,
    path: String,
}

impl Replay {
    /// Opens the bag directory (or `.mcap` file) at `path`.
    pub fn open(path: &Path) -> Result<Self> {
        let shown = path.display().to_string();
        let bag = BagReader::open(path).map_err(|source| ViewError::Bag {
            path: shown.clone(),
            source,
        })?;
        Ok(Self { bag, path: shown })
    }

    /// A hub advertising the bag's topics with their stored schemas, drawing the bag's
    /// `/robot_description` if it has one (else the packaged robot).
    pub fn hub(&self) -> Result<Arc<Hub>> {
        let channels = self
            .bag
            .topics()
            .iter()
            .map(|t| (t.name.clone(), t.type_name.clone(), t.schema_text.clone()))
            .collect();
        let urdf = self
            .bag
            .messages()
            .find(|m| m.topic == "/robot_description")
            .and_then(|m| from_cdr::<hoppy_ros::msgs::std_msgs::String>(m.data).ok());
        let model = match urdf {
            Some(s) => ViewModel::from_urdf(&s.data).or_else(|e| {
                tracing::warn!(error = %e, "the bag's URDF does not load; drawing the packaged robot");
                ViewModel::packaged()
            })?,
            None => ViewModel::packaged()?,
        };
        Ok(Hub::new(channels, model))
    }

    /// Messages in the bag.
    pub fn len(&self) -> usize {
        self.bag.messages().count()
    }

    /// Whether the bag has no messages.
    pub fn is_empty(&self) -> bool {
        self.bag.messages().next().is_none()
    }

    /// Plays the bag into `hub` at `rate` times the recorded speed (log times), once or in a
    /// loop, until `stop` is set. Returns the number of messages fed.
    pub fn play(&self, hub: &Arc<Hub>, rate: f64, looping: bool, stop: &AtomicBool) -> Result<u64> {
        if !(rate.is_finite() && rate > 0.0 && rate <= 1000.0) {
            return Err(ViewError::BadSetting {
                name: "rate",
                value: rate.to_string(),
                reason: "must be within (0, 1000]".into(),
            });
        }
        let mut feeder = Feeder::new(Arc::clone(hub));
        let mut fed = 0u64;
        loop {
            let mut start: Option<(u64, Instant)> = None;
            for m in self.bag.messages() {
                if stop.load(Ordering::Acquire) {
                    return Ok(fed);
                }
                let (t0, wall0) = *start.get_or_insert((m.log_time_ns, Instant::now()));
                let due = wall0
                    + Duration::from_secs_f64(
                        m.log_time_ns.saturating_sub(t0) as f64 * 1e-9 / rate,
                    );
                let now = Instant::now();
                if due > now {
                    std::thread::sleep(due - now);
                }
                feeder.feed(m.topic, m.type_name, m.log_time_ns, Arc::from(m.data));
                fed += 1;
            }
            tracing::info!(bag = %self.path, fed, "replay reached the end");
            if !looping {
                return Ok(fed);
            }
        }
    }
}

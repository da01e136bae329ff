//! The hub between the data source (DDS or a bag) and the clients (pages, Foxglove).
//!
//! The source side only ever takes a short lock and never waits for a client: Foxglove
//! clients get bounded queues filled with `try_send` (a full queue drops the message and
//! counts it), pages read a bounded ring of samples at their own pace (a page that falls
//! behind skips to what the ring still holds).

use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex, MutexGuard};

use serde::Serialize;

use crate::model::{ModelInfo, ViewModel};
use crate::page::{HopEvent, Sample};

/// One topic as the Foxglove server advertises it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Channel {
    /// Channel id (1-based, stable for the server's life).
    pub id: u32,
    /// Topic name.
    pub topic: String,
    /// ROS type name, `pkg/msg/Type`.
    #[serde(rename = "schemaName")]
    pub schema_name: String,
    /// The `ros2msg` definition text.
    pub schema: String,
}

/// Samples kept for pages (1 kHz: about 8 s).
pub const SAMPLE_RING: usize = 8192;
/// Hop summaries kept for pages.
pub const HOP_RING: usize = 512;
/// Messages queued per Foxglove client before new ones are dropped.
pub const FOXGLOVE_QUEUE: usize = 4096;

/// Something a page asked for, handed to the source (which owns the publishers).
#[derive(Debug, Clone, PartialEq)]
pub enum Control {
    /// Commanded forward speed (m/s) on `/cmd_speed`.
    Speed(f64),
    /// The controller's vertical force peak (N), the hop height knob.
    VerticalPeak(f64),
    /// A push on the boom (N, world x, y, z) on `/sim/kick`.
    Kick([f64; 3]),
    /// Pause (`true`) or resume the simulation on `/sim/pause`.
    Pause(bool),
    /// Reset the simulation on `/sim/reset`.
    Reset,
}

/// A message queued for one Foxglove client.
#[derive(Debug, Clone)]
pub struct FoxMessage {
    /// Subscription id chosen by the client.
    pub subscription: u32,
    /// Timestamp (ns).
    pub stamp_ns: u64,
    /// CDR bytes, encapsulation header included.
    pub data: Arc<[u8]>,
}

struct FoxClient {
    id: u64,
    /// (subscription id, channel id)
    subs: Vec<(u32, u32)>,
    tx: SyncSender<FoxMessage>,
}

struct Inner {
    model: Arc<ViewModel>,
    model_version: u64,
    samples: VecDeque<(u64, Arc<Sample>)>,
    next_sample: u64,
    hops: VecDeque<(u64, HopEvent)>,
    next_hop: u64,
    status: serde_json::Map<String, serde_json::Value>,
    /// Latest message per channel (by index), for latched topics and late subscribers.
    latest: Vec<Option<(u64, Arc<[u8]>)>>,
    fox: Vec<FoxClient>,
    next_fox: u64,
    controls: Option<SyncSender<Control>>,
    now_ns: u64,
}

/// Shared state; cheap to clone through an `Arc`.
pub struct Hub {
    channels: Vec<Channel>,
    latched: Vec<bool>,
    inner: Mutex<Inner>,
    dropped: AtomicU64,
    delivered: AtomicU64,
}

/// What a page gets when it polls.
#[derive(Debug, Clone, Default)]
pub struct PageUpdate {
    /// The model, if it changed since the page's last poll.
    pub model: Option<ModelInfo>,
    /// New samples, oldest first.
    pub samples: Vec<Arc<Sample>>,
    /// New hop summaries.
    pub hops: Vec<HopEvent>,
    /// Status values (commanded speed, controller and simulator diagnostics, ...).
    pub status: serde_json::Map<String, serde_json::Value>,
}

/// A page's read position.
#[derive(Debug, Clone, Copy, Default)]
pub struct PageCursor {
    model_version: u64,
    sample: u64,
    hop: u64,
}

impl Hub {
    /// A hub advertising `channels` (ids are assigned in order, from 1), drawing `model`.
    /// `latched` topics (e.g. `/robot_description`) are resent to each new subscriber.
    pub fn new(channels: Vec<(String, String, String)>, model: ViewModel) -> Arc<Hub> {
        let n = channels.len();
        let latched = channels
            .iter()
            .map(|(t, _, _)| t == "/robot_description" || t == "/tf_static")
            .collect();
        let channels = channels
            .into_iter()
            .enumerate()
            .map(|(i, (topic, schema_name, schema))| Channel {
                id: i as u32 + 1,
                topic,
                schema_name,
                schema,
            })
            .collect();
        Arc::new(Hub {
            channels,
            latched,
            inner: Mutex::new(Inner {
                model: Arc::new(model),
                model_version: 1,
                samples: VecDeque::with_capacity(SAMPLE_RING),
                next_sample: 1,
                hops: VecDeque::new(),
                next_hop: 1,
                status: serde_json::Map::new(),
                latest: vec![None; n],
                fox: Vec::new(),
                next_fox: 1,
                controls: None,
                now_ns: 0,
            }),
            dropped: AtomicU64::new(0),
            delivered: AtomicU64::new(0),
        })
    }

    fn lock(&self) -> MutexGuard<'_, Inner> {
        // A panicking client thread must not take the source down with it.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The advertised channels.
    pub fn channels(&self) -> &[Channel] {
        &self.channels
    }

    /// Index of `topic` in [`Hub::channels`].
    pub fn channel_index(&self, topic: &str) -> Option<usize> {
        self.channels.iter().position(|c| c.topic == topic)
    }

    /// The model pages draw.
    pub fn model(&self) -> Arc<ViewModel> {
        Arc::clone(&self.lock().model)
    }

    /// Replaces the model (a new `/robot_description`).
    pub fn set_model(&self, model: ViewModel) {
        let mut g = self.lock();
        g.model = Arc::new(model);
        g.model_version += 1;
    }

    /// Latest data time (ns): the newest stamp ingested.
    pub fn now_ns(&self) -> u64 {
        self.lock().now_ns
    }

    /// Fans a message of channel `index` out to the Foxglove clients subscribed to it.
    /// Never blocks: a full client queue drops the message ([`Hub::dropped`]).
    pub fn publish(&self, index: usize, stamp_ns: u64, data: Arc<[u8]>) {
        let Some(ch) = self.channels.get(index) else {
            return;
        };
        let mut g = self.lock();
        g.now_ns = g.now_ns.max(stamp_ns);
        if let Some(slot) = g.latest.get_mut(index) {
            *slot = Some((stamp_ns, Arc::clone(&data)));
        }
        let mut gone = Vec::new();
        for c in &g.fox {
            for &(sub, chan) in &c.subs {
                if chan != ch.id {
                    continue;
                }
                let m = FoxMessage {
                    subscription: sub,
                    stamp_ns,
                    data: Arc::clone(&data),
                };
                match c.tx.try_send(m) {
                    Ok(()) => {
                        self.delivered.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(TrySendError::Full(_)) => {
                        self.dropped.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(TrySendError::Disconnected(_)) => gone.push(c.id),
                }
            }
        }
        if !gone.is_empty() {
            g.fox.retain(|c| !gone.contains(&c.id));
        }
    }

    /// Messages dropped for slow Foxglove clients so far.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Messages queued for Foxglove clients so far.
    pub fn delivered(&self) -> u64 {
        self.delivered.load(Ordering::Relaxed)
    }

    /// Registers a Foxglove client; returns its id and queue.
    pub fn add_foxglove_client(&self) -> (u64, Receiver<FoxMessage>) {
        let (tx, rx) = std::sync::mpsc::sync_channel(FOXGLOVE_QUEUE);
        let mut g = self.lock();
        let id = g.next_fox;
        g.next_fox += 1;
        g.fox.push(FoxClient {
            id,
            subs: Vec::new(),
            tx,
        });
        (id, rx)
    }

    /// Removes a Foxglove client.
    pub fn remove_foxglove_client(&self, id: u64) {
        self.lock().fox.retain(|c| c.id != id);
    }

    /// Subscribes client `id` to `channel` under the client's `subscription` id; a latched
    /// channel's latest message is queued at once. `false`: no such channel.
    pub fn subscribe(&self, id: u64, subscription: u32, channel: u32) -> bool {
        let Some(index) = self.channels.iter().position(|c| c.id == channel) else {
            return false;
        };
        let mut g = self.lock();
        let latest = if self.latched[index] {
            g.latest[index].clone()
        } else {
            None
        };
        if let Some(c) = g.fox.iter_mut().find(|c| c.id == id) {
            c.subs.retain(|&(s, _)| s != subscription);
            c.subs.push((subscription, channel));
            if let Some((stamp_ns, data)) = latest {
                let _ = c.tx.try_send(FoxMessage {
                    subscription,
                    stamp_ns,
                    data,
                });
            }
        }
        true
    }

    /// Drops subscription `subscription` of client `id`.
    pub fn unsubscribe(&self, id: u64, subscription: u32) {
        let mut g = self.lock();
        if let Some(c) = g.fox.iter_mut().find(|c| c.id == id) {
            c.subs.retain(|&(s, _)| s != subscription);
        }
    }

    /// Adds a sample for the pages (the ring drops the oldest).
    pub fn push_sample(&self, s: Sample) {
        let mut g = self.lock();
        let seq = g.next_sample;
        g.next_sample += 1;
        if g.samples.len() == SAMPLE_RING {
            g.samples.pop_front();
        }
        g.samples.push_back((seq, Arc::new(s)));
    }

    /// Adds a hop summary for the pages.
    pub fn push_hop(&self, h: HopEvent) {
        let mut g = self.lock();
        let seq = g.next_hop;
        g.next_hop += 1;
        if g.hops.len() == HOP_RING {
            g.hops.pop_front();
        }
        g.hops.push_back((seq, h));
    }

    /// Sets one status value shown on the pages.
    pub fn set_status(&self, key: &str, value: serde_json::Value) {
        self.lock().status.insert(key.to_string(), value);
    }

    /// One status value.
    pub fn status(&self, key: &str) -> Option<serde_json::Value> {
        self.lock().status.get(key).cloned()
    }

    /// Everything new for a page since `cursor` (the model on the first poll).
    pub fn poll_page(&self, cursor: &mut PageCursor) -> PageUpdate {
        let g = self.lock();
        let mut u = PageUpdate::default();
        if cursor.model_version != g.model_version {
            cursor.model_version = g.model_version;
            u.model = Some(g.model.info().clone());
        }
        // Only what is newer than the cursor; a page that fell behind skips ahead.
        let start = g.samples.partition_point(|(seq, _)| *seq <= cursor.sample);
        u.samples = g
            .samples
            .iter()
            .skip(start)
            .map(|(_, s)| Arc::clone(s))
            .collect();
        cursor.sample = g.next_sample - 1;
        let start = g.hops.partition_point(|(seq, _)| *seq <= cursor.hop);
        u.hops = g.hops.iter().skip(start).map(|(_, h)| h.clone()).collect();
        cursor.hop = g.next_hop - 1;
        u.status = g.status.clone();
        u
    }

    /// Where page controls go; `None` (replay) makes the pages read-only.
    pub fn set_controls(&self, tx: Option<SyncSender<Control>>) {
        self.lock().controls = tx;
    }

    /// Whether controls are connected.
    pub fn has_controls(&self) -> bool {
        self.lock().controls.is_some()
    }

    /// Hands a control request to the source. `false`: no controls, or the queue is full.
    pub fn control(&self, c: Control) -> bool {
        let g = self.lock();
        match &g.controls {
            Some(tx) => tx.try_send(c).is_ok(),
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hub() -> Arc<Hub> {
        Hub::new(
            vec![
                (
                    "/joint_states".into(),
                    "sensor_msgs/msg/JointState".into(),
                    "x".into(),
                ),
                (
                    "/robot_description".into(),
                    "std_msgs/msg/String".into(),
                    "y".into(),
                ),
            ],
            ViewModel::packaged().unwrap(),
        )
    }

    #[test]
    fn a_slow_foxglove_client_loses_messages_but_never_blocks_the_source() {
        let h = hub();
        let (id, rx) = h.add_foxglove_client();
        assert!(h.subscribe(id, 7, 1));
        let data: Arc<[u8]> = Arc::from(vec![0u8, 1, 0, 0].into_boxed_slice());
        for i in 0..(FOXGLOVE_QUEUE as u64 + 100) {
            h.publish(0, i, Arc::clone(&data));
        }
        assert_eq!(h.dropped(), 100);
        assert_eq!(rx.try_iter().count(), FOXGLOVE_QUEUE);
        // Unsubscribed: nothing more arrives.
        h.unsubscribe(id, 7);
        h.publish(0, 1, data);
        assert_eq!(rx.try_iter().count(), 0);
    }

    #[test]
    fn latched_channels_reach_late_subscribers_and_unknown_channels_are_refused() {
        let h = hub();
        let data: Arc<[u8]> = Arc::from(vec![9u8; 8].into_boxed_slice());
        h.publish(1, 5, Arc::clone(&data));
        h.publish(0, 6, Arc::clone(&data));
        let (id, rx) = h.add_foxglove_client();
        assert!(!h.subscribe(id, 1, 99));
        assert!(h.subscribe(id, 1, 1));
        assert!(h.subscribe(id, 2, 2));
        let got: Vec<FoxMessage> = rx.try_iter().collect();
        assert_eq!(got.len(), 1);
        assert_eq!((got[0].subscription, got[0].stamp_ns), (2, 5));
    }

    #[test]
    fn a_page_that_falls_behind_skips_to_the_ring() {
        let h = hub();
        let mut cursor = PageCursor::default();
        let first = h.poll_page(&mut cursor);
        assert!(first.model.is_some());
        for i in 0..(SAMPLE_RING + 10) {
            h.push_sample(Sample {
                t: i as f64,
                ..Sample::default()
            });
        }
        let u = h.poll_page(&mut cursor);
        assert!(u.model.is_none());
        assert_eq!(u.samples.len(), SAMPLE_RING);
        assert_eq!(u.samples[0].t, 10.0);
        h.push_sample(Sample::default());
        assert_eq!(h.poll_page(&mut cursor).samples.len(), 1);
        assert!(h.poll_page(&mut cursor).samples.is_empty());
    }
}

//! [`Listener`]: a subscription whose samples are handed to a callback on the DDS event
//! loop's own thread, as soon as they are stored (RustDDS patch 8, `third_party/README.md`).
//!
//! A [`Subscription`] waited on by an application thread costs each sample a thread
//! hand-off: the event loop stores it and wakes the waiting thread (a socketpair byte, a
//! scheduler wake-up, a poll round). A listener runs where the sample arrives, so a reply
//! published from it (a pong, a command computed from a state) leaves without that hand-off,
//! as with DDS's `on_data_available` listeners and Cyclone's `ddsperf`.
//!
//! The callback shares the event loop with every other reader and writer of the node's
//! participant, acknowledgements included: it must be short and must not block. Publishing
//! from it is fine (our KeepLast writers never block, RustDDS patch 7).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use hoppy_msgs::RosMessage;
use ros2_client::MessageInfo;

use crate::node::Subscription;

/// Consecutive take errors (undecodable samples, each counted and logged) after which one
/// call of the callback gives up; the next sample calls it again.
const MAX_ERRORS_PER_CALL: usize = 64;

/// A subscription with a callback on the DDS event loop's thread. Dropping it stops the
/// callback: the drop waits for a running call to end, and no call starts after it (so it
/// must not be dropped from its own callback, which would wait for itself).
pub struct Listener<T: RosMessage> {
    subscription: Arc<Subscription<T>>,
    guid: rustdds::GUID,
    panicked: Arc<AtomicBool>,
}

impl<T: RosMessage + 'static> Listener<T> {
    /// Calls `on_sample` with every sample of `subscription`, on the event loop's thread.
    /// Samples already waiting are handed over at once, on this thread. A sample that cannot
    /// be decoded is counted in [`Subscription::errors`] and logged, and skipped. A callback
    /// that panics is not called again ([`Self::panicked`]); the event loop, and every other
    /// reader and writer of the node, go on.
    pub fn new<F>(subscription: Subscription<T>, on_sample: F) -> Self
    where
        F: FnMut(T, MessageInfo) + Send + 'static,
    {
        let subscription = Arc::new(subscription);
        let guid = subscription.guid();
        let on_sample = Arc::new(Mutex::new(on_sample));
        let panicked = Arc::new(AtomicBool::new(false));
        let drain = {
            let subscription = Arc::downgrade(&subscription);
            let (on_sample, panicked) = (on_sample.clone(), panicked.clone());
            move || {
                // The Listener clears this callback before it drops the subscription.
                if let Some(subscription) = subscription.upgrade() {
                    guarded(&subscription, &on_sample, &panicked);
                }
            }
        };
        rustdds::set_reader_listener(guid, Some(Box::new(drain)));
        // Samples stored before the listener was set were announced to nobody.
        guarded(&subscription, &on_sample, &panicked);
        Listener {
            subscription,
            guid,
            panicked,
        }
    }

    /// Whether the callback panicked (it is not called any more).
    pub fn panicked(&self) -> bool {
        self.panicked.load(Ordering::Relaxed)
    }

    /// The subscription (its topic and counters).
    pub fn subscription(&self) -> &Subscription<T> {
        &self.subscription
    }
}

impl<T: RosMessage> Drop for Listener<T> {
    fn drop(&mut self) {
        rustdds::set_reader_listener(self.guid, None);
    }
}

/// [`take_all`], unless the callback has panicked before; a panic now is caught (it would
/// end the DDS event loop's thread, and with it all of the node's DDS traffic) and logged.
fn guarded<T: RosMessage, F: FnMut(T, MessageInfo)>(
    subscription: &Subscription<T>,
    on_sample: &Mutex<F>,
    panicked: &AtomicBool,
) {
    if panicked.load(Ordering::Relaxed) {
        return;
    }
    let mut on_sample = on_sample.lock().unwrap_or_else(|e| e.into_inner());
    if catch_unwind(AssertUnwindSafe(|| take_all(subscription, &mut *on_sample))).is_err() {
        panicked.store(true, Ordering::Relaxed);
        tracing::error!(
            topic = subscription.topic(),
            "the listener's callback panicked: it is not called any more"
        );
    }
}

fn take_all<T: RosMessage>(
    subscription: &Subscription<T>,
    on_sample: &mut impl FnMut(T, MessageInfo),
) {
    let mut errors = 0;
    loop {
        match subscription.take_with_info() {
            Ok(Some((msg, info))) => on_sample(msg, info),
            Ok(None) => return,
            Err(e) => {
                tracing::warn!(topic = subscription.topic(), error = %e, "sample dropped");
                errors += 1;
                if errors >= MAX_ERRORS_PER_CALL {
                    return;
                }
            }
        }
    }
}

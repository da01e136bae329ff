//! The node's service thread: answers the six parameter services, publishes
//! `/parameter_events`, and feeds `/clock` into the node clock. It blocks on one `mio::Poll`
//! over all its DDS readers plus a waker, so it costs nothing while idle.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use hoppy_msgs::rcl_interfaces::{
    self as rcl, DescribeParametersResponse, GetParameterTypesResponse, GetParametersResponse,
    ListParametersResponse, ParameterEvent, SetParametersAtomicallyResponse, SetParametersResponse,
};
use hoppy_msgs::rosgraph_msgs::Clock as ClockMsg;
use hoppy_msgs::RosService;
use ros2_client::Server;

use crate::clock::Clock;
use crate::node::Publisher;
use crate::param_value::ParamValue;
use crate::params::{Param, ParamStore};
use crate::wire::Wire;
use crate::{Result, RosError};

pub(crate) type Srv<S> =
    Server<Wire<<S as RosService>::Request>, Wire<<S as RosService>::Response>>;

/// The six `rcl_interfaces` parameter servers of a node.
pub(crate) struct ParamServers {
    /// Where the replies go: the node's participant (any GUID of it) and fully qualified
    /// name (the reply topics are `rr<node>/<service>Reply`).
    pub participant: rustdds::GUID,
    pub node: String,
    pub list: Srv<rcl::ListParameters>,
    pub get: Srv<rcl::GetParameters>,
    pub set: Srv<rcl::SetParameters>,
    pub set_atomically: Srv<rcl::SetParametersAtomically>,
    pub describe: Srv<rcl::DescribeParameters>,
    pub types: Srv<rcl::GetParameterTypes>,
}

const WAKE: mio::Token = mio::Token(100);
const CLOCK: mio::Token = mio::Token(101);

pub(crate) struct Spin {
    poll: mio::Poll,
    waker: Arc<mio::Waker>,
    servers: ParamServers,
    events: Publisher<ParameterEvent>,
    clock_sub: Option<ros2_client::Subscription<ClockMsg>>,
    params: Arc<ParamStore>,
    clock: Clock,
    use_sim_time: Param<bool>,
    stop: Arc<AtomicBool>,
}

/// Wire parameters to store values; `Err(reason)` for an unknown type code.
fn to_values(params: &[rcl::Parameter]) -> Vec<(String, Result<Option<ParamValue>, String>)> {
    params
        .iter()
        .map(|p| (p.name.clone(), ParamValue::from_wire(&p.value)))
        .collect()
}

fn set_each(store: &ParamStore, params: &[rcl::Parameter]) -> Vec<rcl::SetParametersResult> {
    to_values(params)
        .into_iter()
        .map(|(name, value)| match value {
            Ok(v) => store
                .set_values(&[(name, v)])
                .into_iter()
                .next()
                .unwrap_or_default(),
            Err(reason) => rcl::SetParametersResult {
                successful: false,
                reason,
            },
        })
        .collect()
}

fn set_all(store: &ParamStore, params: &[rcl::Parameter]) -> rcl::SetParametersResult {
    let mut values = Vec::with_capacity(params.len());
    for (name, value) in to_values(params) {
        match value {
            Ok(v) => values.push((name, v)),
            Err(reason) => {
                return rcl::SetParametersResult {
                    successful: false,
                    reason: format!("{name}: {reason}"),
                }
            }
        }
    }
    store.set_atomically(&values)
}

fn io_err(what: &str, e: std::io::Error) -> RosError {
    RosError::Io {
        what: what.into(),
        source: e,
    }
}

/// How long a reply waits for the requesting client's reply reader to be matched: as long as
/// rmw_fastrtps waits (its reply writer's reliability `max_blocking_time`, 100 ms by default).
const REPLY_READER_WAIT: Duration = Duration::from_millis(100);

/// Waits up to `max_wait` until the reply writer on `topic` has matched a reader of the
/// client that sent request `client`, as rmw_cyclonedds and rmw_fastrtps do before they
/// reply: the request can come before this node has discovered the client's reply reader
/// (discovery of one endpoint lagging the other), and a reply written then is lost to that
/// volatile reader. A client is known by its participant, the first 8 bytes of its GUID
/// prefix: the Cyclone service mapping carries only those of the request writer's GUID.
fn reply_reader_matched(
    participant: rustdds::GUID,
    topic: &str,
    client: ros2_client::Gid,
    max_wait: Duration,
) -> bool {
    let client = rustdds::GUID::from(client).to_bytes();
    let end = Instant::now() + max_wait;
    loop {
        let readers = rustdds::matched_readers(participant, topic);
        if readers.iter().any(|r| r.to_bytes()[..8] == client[..8]) {
            return true;
        }
        if Instant::now() >= end {
            return false;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

macro_rules! serve {
    ($servers:expr, $server:ident, $name:literal, |$req:ident| $body:expr) => {{
        let server = &$servers.$server;
        loop {
            match server.receive_request() {
                Ok(Some((id, Wire($req)))) => {
                    tracing::debug!(service = $name, request = ?$req, "parameter request");
                    let response = $body;
                    let topic = format!("rr{}/{}Reply", $servers.node, $name);
                    let client = id.writer_gid;
                    if !reply_reader_matched($servers.participant, &topic, client, REPLY_READER_WAIT) {
                        tracing::warn!(
                            service = $name,
                            ?client,
                            "the client's reply reader is not matched: the reply may be lost"
                        );
                    }
                    if let Err(e) = server.send_response(id, Wire(response)) {
                        tracing::warn!(service = $name, error = ?e, "cannot send response");
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    tracing::warn!(service = $name, error = ?e, "bad request");
                    break;
                }
            }
        }
    }};
}

impl Spin {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        mut servers: ParamServers,
        events: Publisher<ParameterEvent>,
        mut clock_sub: Option<ros2_client::Subscription<ClockMsg>>,
        params: Arc<ParamStore>,
        clock: Clock,
        use_sim_time: Param<bool>,
        stop: Arc<AtomicBool>,
    ) -> Result<Spin> {
        let poll = mio::Poll::new().map_err(|e| io_err("creating the service poll", e))?;
        let waker = Arc::new(
            mio::Waker::new(poll.registry(), WAKE)
                .map_err(|e| io_err("creating the service waker", e))?,
        );
        let reg = poll.registry();
        let r = mio::Interest::READABLE;
        let register =
            |res: std::io::Result<()>| res.map_err(|e| io_err("registering a service", e));
        register(reg.register(&mut servers.list, mio::Token(0), r))?;
        register(reg.register(&mut servers.get, mio::Token(1), r))?;
        register(reg.register(&mut servers.set, mio::Token(2), r))?;
        register(reg.register(&mut servers.set_atomically, mio::Token(3), r))?;
        register(reg.register(&mut servers.describe, mio::Token(4), r))?;
        register(reg.register(&mut servers.types, mio::Token(5), r))?;
        if let Some(sub) = clock_sub.as_mut() {
            register(reg.register(sub, CLOCK, r))?;
        }
        Ok(Spin {
            poll,
            waker,
            servers,
            events,
            clock_sub,
            params,
            clock,
            use_sim_time,
            stop,
        })
    }

    pub(crate) fn waker(&self) -> Arc<mio::Waker> {
        Arc::clone(&self.waker)
    }

    pub(crate) fn run(mut self) {
        let mut events = mio::Events::with_capacity(16);
        while !self.stop.load(Ordering::Acquire) {
            // Blocks until a request, a /clock sample or a wake-up; the timeout only bounds
            // how late a stop request can be noticed if a wake-up were lost.
            if let Err(e) = self
                .poll
                .poll(&mut events, Some(Duration::from_millis(500)))
            {
                if e.kind() != std::io::ErrorKind::Interrupted {
                    tracing::warn!(error = %e, "service poll failed");
                    std::thread::sleep(Duration::from_millis(10));
                }
            }
            self.drain_clock();
            self.serve_all();
            self.publish_events();
            if let Some(on) = self.use_sim_time_changed() {
                self.clock.set_use_sim_time(on);
            }
        }
    }

    fn drain_clock(&self) {
        let Some(sub) = &self.clock_sub else { return };
        let mut last = None;
        loop {
            match sub.take() {
                Ok(Some((m, _))) => last = Some(m),
                Ok(None) => break,
                Err(e) => {
                    tracing::warn!(error = ?e, "bad /clock sample");
                    break;
                }
            }
        }
        if let Some(m) = last {
            self.clock.set_nanos(m.clock.to_nanos());
        }
    }

    fn use_sim_time_changed(&mut self) -> Option<bool> {
        self.use_sim_time.changed()
    }

    fn serve_all(&mut self) {
        let p = &self.params;
        let s = &self.servers;
        serve!(s, list, "list_parameters", |req| ListParametersResponse {
            result: p.list(&req.prefixes, req.depth),
        });
        serve!(s, get, "get_parameters", |req| GetParametersResponse {
            values: p
                .get_many(&req.names)
                .into_iter()
                .map(|v| v.map(|v| v.to_wire()).unwrap_or_default())
                .collect(),
        });
        serve!(s, set, "set_parameters", |req| SetParametersResponse {
            results: set_each(p, &req.parameters),
        });
        serve!(s, set_atomically, "set_parameters_atomically", |req| {
            SetParametersAtomicallyResponse {
                result: set_all(p, &req.parameters),
            }
        });
        serve!(s, describe, "describe_parameters", |req| {
            DescribeParametersResponse {
                descriptors: p.describe(&req.names),
            }
        });
        serve!(s, types, "get_parameter_types", |req| {
            GetParameterTypesResponse {
                types: p.types(&req.names),
            }
        });
    }

    fn publish_events(&self) {
        for ev in self.params.take_events() {
            if let Err(e) = self.events.publish(ev) {
                tracing::warn!(error = %e, "cannot publish /parameter_events");
            }
        }
    }
}

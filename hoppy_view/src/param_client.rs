//! A minimal `rcl_interfaces/srv/SetParameters` client (hoppy_ros only serves parameters),
//! on its own loopback-aware participant, used for the controller's hop-height knob.

use std::time::{Duration, Instant};

use hoppy_ros::env::RosEnv;
use hoppy_ros::msgs::rcl_interfaces::{Parameter, SetParametersRequest, SetParametersResponse};
use hoppy_ros::wire::Wire;
use hoppy_ros::{qos, ParamValue};
use ros2_client::{Name, NodeName, NodeOptions, ServiceMapping, ServiceTypeName};

use crate::{Result, ViewError};

/// How long one attempt waits for the reply; the request is resent (a set is idempotent)
/// because the first one can go out before discovery has matched the service.
const ATTEMPT: Duration = Duration::from_millis(300);

/// Sets parameters of one remote node.
pub struct ParamClient {
    target: String,
    client: ros2_client::Client<Wire<SetParametersRequest>, Wire<SetParametersResponse>>,
    _node: ros2_client::Node,
    _context: ros2_client::Context,
}

fn dds(what: &str) -> impl FnOnce(String) -> ViewError + '_ {
    move |reason| ViewError::Dds {
        what: what.into(),
        reason,
    }
}

impl ParamClient {
    /// A client of `target`'s (`/ns/name`) parameter services, in the environment's domain.
    pub fn new(target: &str) -> Result<Self> {
        let env = RosEnv::from_env()?;
        let participant = env
            .participant_builder()
            .build()
            .map_err(|e| dds("participant")(format!("{e:?}")))?;
        let context = ros2_client::Context::from_domain_participant(participant)
            .map_err(|e| dds("context")(format!("{e:?}")))?;
        let mut node = context
            .new_node(
                NodeName::new("/", "hoppy_view_params")
                    .map_err(|e| dds("node name")(format!("{e:?}")))?,
                NodeOptions::new()
                    .enable_rosout(false)
                    .start_parameter_services(false),
            )
            .map_err(|e| dds("node")(format!("{e:?}")))?;
        let name = Name::new(target, "set_parameters")
            .map_err(|e| dds("service name")(format!("{e:?}")))?;
        let client = node
            .create_client::<Wire<SetParametersRequest>, Wire<SetParametersResponse>>(
                ServiceMapping::Cyclone,
                &name,
                &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
                qos::SERVICES,
                qos::SERVICES,
            )
            .map_err(|e| dds("client")(format!("{e:?}")))?;
        Ok(Self {
            target: target.to_string(),
            client,
            _node: node,
            _context: context,
        })
    }

    /// Sets `name` to `value`, waiting up to `timeout` for the node's answer.
    pub fn set(&self, name: &str, value: ParamValue, timeout: Duration) -> Result<()> {
        let err = |reason: String| ViewError::Param {
            node: self.target.clone(),
            name: name.into(),
            reason,
        };
        let req = SetParametersRequest {
            parameters: vec![Parameter {
                name: name.into(),
                value: value.to_wire(),
            }],
        };
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            let id = self
                .client
                .send_request(Wire(req.clone()))
                .map_err(|e| err(format!("sending: {e:?}")))?;
            let attempt = Instant::now() + ATTEMPT;
            while Instant::now() < attempt {
                match self.client.receive_response() {
                    Ok(Some((rid, Wire(resp)))) if rid == id => {
                        return match resp.results.first() {
                            Some(r) if r.successful => Ok(()),
                            Some(r) => Err(err(r.reason.clone())),
                            None => Err(err("empty reply".into())),
                        };
                    }
                    Ok(_) => std::thread::sleep(Duration::from_millis(5)),
                    Err(e) => return Err(err(format!("reply: {e:?}"))),
                }
            }
        }
        Err(err(format!("no reply within {timeout:?}")))
    }
}

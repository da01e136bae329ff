#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod log_line;
mod netns;
mod process;
mod reference;
mod temp;

pub use log_line::log_field;
pub use netns::{in_netns, netns_command, IN_NETNS_VAR, NETNS_SCRIPT};
pub use process::{
    descendant, stat_fields, stat_state, stdout_of, wait_for_descendant, KillOnDrop,
};
pub use reference::in_process_hop_table;
pub use temp::TempDir;

#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod error;
pub mod foxglove;
pub mod hub;
pub mod live;
pub mod model;
pub mod page;
pub mod param_client;
pub mod replay;
pub mod server;

pub use error::{Result, ViewError};
pub use hub::{Channel, Control, Hub};
pub use live::LiveOptions;
pub use model::ViewModel;
pub use replay::Replay;
pub use server::{Server, ServerOptions};

pub mod golden;
pub mod rig;

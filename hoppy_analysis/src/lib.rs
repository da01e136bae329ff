//! Turns HOPPY bags into per-hop tables, summaries, plots and animations.
#![warn(missing_docs)]

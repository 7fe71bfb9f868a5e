//! Studies over many runs: the thesis's trade studies, robustness to speed, wing mass and bandwidth, the
//! validity maps.

pub mod gust;
pub mod robustness;
pub mod trade;
pub mod validity;

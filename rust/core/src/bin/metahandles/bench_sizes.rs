//! The network sizes the benchmarks of the networks and the losses run at, by default the
//! authors' (4096 points, 50 control points, 15 handles).

#[derive(clap::Args)]
pub struct Sizes {
    /// Points per cloud (p).
    #[arg(long, default_value_t = 4096)]
    pub points: usize,
    #[arg(long, default_value_t = 50)]
    pub control_points: usize,
    #[arg(long, default_value_t = 15)]
    pub handles: usize,
}

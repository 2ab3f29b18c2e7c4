//! `splajn bench` (see the benchmark issue): placeholder until the
//! workloads land.

use clap::Args;

use crate::Failure;

#[derive(Args)]
pub struct BenchArgs {
    /// A short run.
    #[arg(long)]
    pub quick: bool,
    /// JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(_a: BenchArgs) -> Result<(), Failure> {
    Err(Failure("not implemented yet".into()))
}

//! The campaign: definition (campaign files), dispersions, and the parallel runner
//! (docs/campaigns.md, docs/results.md).

pub mod definition;
pub mod dispersion;
pub mod replay;
mod rows;
pub mod runner;
pub mod tables;
mod verdict;

pub use definition::{Campaign, RunInputs, Sampling, SuccessCriteria};
pub use dispersion::Distribution;
pub use runner::{
    CampaignError, CampaignSummary, Progress, RunOptions, Shard, run_campaign,
    run_campaign_observed,
};

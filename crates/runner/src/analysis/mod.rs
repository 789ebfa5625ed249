//! Questions asked of results tables: the best runs by a metric (`best`), regression
//! baselines (`check`), two tables side by side (`compare`), Sobol' and Morris
//! sensitivity measures, the Pareto fronts of a tuning (`pareto`), Monte Carlo summaries
//! of replicated configurations (`replicates`), and the scenario of any row rebuilt from
//! its table (`replay`), and the integration-step check of a table's rows (`step_check`).

pub mod baseline;
pub mod compare;
pub mod pareto;
pub mod query;
pub mod replay;
pub mod replicates;
pub mod sensitivity;
pub mod step_check;

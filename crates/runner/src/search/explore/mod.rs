//! Adaptive boundary search (`wmr explore`): where in a plane (or a line, or a box) of
//! one to three parameters a run changes side of a boundary — it stops converging, its
//! error crosses a threshold, or one controller stops beating another — found with far
//! fewer runs than a dense grid of the same resolution.
//!
//! # The lattice
//!
//! Each axis `k` spans `[low, high]` (linearly, or logarithmically with `log = true`)
//! with `n = (initial − 1) · 2^levels + 1` nodes: the *finest lattice*. A node is named
//! by its integer coordinates `c ∈ [0, n)^d` and its id `Σ c_k · n^k`. A *cell of level
//! ℓ* is a box of side `s = 2^(levels − ℓ)` lattice steps whose lower corner has
//! coordinates that are multiples of `s`; level 0 is the initial grid, level `levels`
//! the finest cells.
//!
//! # The refinement
//!
//! Generation 0 evaluates every node of the initial grid (`initial^d` points). Each
//! evaluated point gets a *label* from the [`Boundary`]: true on the inside (ok, below
//! the threshold, the first controller better), false outside. A cell is *crossed* when
//! its corners do not all have the same label: the boundary passes through it. Generation
//! `g + 1` evaluates, for every crossed cell of level `g` (and, with `halo`, every cell
//! of level `g` touching one), the `3^d` nodes of its children that are not yet known;
//! the children become the cells of level `g + 1`. The search stops when the finest
//! level is reached (the stated resolution), when no cell is crossed, or when the next
//! generation would exceed the budget (then the boundary is known to the last complete
//! level; a generation is never cut, which would refine one side of the plane only).
//!
//! A dense grid of the finest lattice needs `n^d` points; the refinement needs about
//! `initial^d` plus a constant times the number of finest cells the boundary crosses
//! (`∝ n^(d−1)`), so the saving grows with the resolution. Like every sampling
//! method, it cannot see a part of the boundary that enters and leaves a cell of the
//! initial grid through the same face (an island, a thin tongue) unless a neighbour is
//! crossed and `halo` is on: the initial grid must resolve the boundary's topology.
//!
//! # Determinism and resume
//!
//! Nodes of a generation are taken in increasing id, the runs of a node in the order
//! of [`Boundary::presets`], and run indices are handed out in that order, generation
//! after generation. So the whole search — which points, in which order, with which
//! indices — is a function of the outcomes, which are a function of the scenarios: a
//! resumed search replays the generations, takes the outcomes of finished runs from the
//! journal, and simulates only what is missing.
//!
//! # Reading a result
//!
//! [`BoundaryMap`] labels any point of the box from the evaluated nodes: a point of an
//! evaluated node has its label; a point in a leaf cell (one that was not refined) whose
//! corners agree has theirs; a point in a leaf cell whose corners disagree has the label
//! of its nearest corner. [`compare`] measures how far two maps of the same box disagree
//! (on the finer of two nested lattices), which is how a refinement is checked against
//! a dense grid.

pub mod file;
pub mod read;

use std::collections::{HashMap, HashSet, VecDeque};

use wmr_controller::Preset;
use wmr_model::{METRICS, Named, NoProbe};

use crate::analysis::query::{Direction, direction};
use crate::run::execute::Runs;
use crate::run::rows::{ParamColumn, ResultRow};
use wmr_scenario::params::{ParamRef, ParamValue};
use wmr_scenario::scenario::{Scenario, ScenarioError};
use wmr_scenario::simulation::{Limits, Phase, RunRecord, Status, Workspace, simulate_within};
use wmr_scenario::sweep::design::{as_written, linspace, logspace};

/// The most axes a search may have.
pub const MAX_AXES: usize = 3;
/// The most nodes of the finest lattice (node ids and run counts stay far inside `u32`).
pub const MAX_NODES: u64 = 1 << 26;

/// One searched parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The parameter (a vector parameter written whole moves all its elements).
    pub path: ParamRef,
    /// Lower end.
    pub low: f64,
    /// Upper end.
    pub high: f64,
    /// Nodes equally spaced in `log(value)` rather than in `value`.
    pub log: bool,
}

/// What separates the two sides.
#[derive(Debug, Clone, PartialEq)]
pub enum Boundary {
    /// Inside: the run is `ok`; outside: it diverged, failed or timed out.
    Status,
    /// Inside: the run did not diverge in `phase`; outside: it did. With
    /// [`Phase::StartUp`] this is the boundary of start-up stability (a run that diverges
    /// after the fault is inside); with [`Phase::PostFault`], of the divergences the fault
    /// causes (a run that diverged at start-up never met the fault and is inside).
    Divergence {
        /// The phase.
        phase: Phase,
    },
    /// Inside: the run is `ok` and its `metric` is below (or above) `bound`.
    Threshold {
        /// The metric.
        metric: String,
        /// The threshold.
        bound: f64,
        /// True for `metric < bound`, false for `metric > bound`.
        below: bool,
    },
    /// Inside: `preset`'s `metric` is better (by the metric's direction) than `over`'s
    /// at the same point, or `over` has no value while `preset` has one.
    Advantage {
        /// The metric.
        metric: String,
        /// The controller whose advantage is sought.
        preset: Preset,
        /// The controller it is measured against.
        over: Preset,
    },
}

/// The outcome of one run, as a label needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// The run's status.
    pub status: Status,
    /// The phase it diverged in, if it did.
    pub phase: Option<Phase>,
    /// The boundary's metric, when the run has one.
    pub value: Option<f64>,
}

impl Outcome {
    /// The outcome of `record` for `boundary`.
    pub fn of(record: &RunRecord, boundary: &Boundary) -> Self {
        let value = boundary.metric().and_then(|metric| {
            let k = METRICS.iter().position(|m| m.name == metric)?;
            record.metrics.as_ref().and_then(|m| m.values()[k]).filter(|v| v.is_finite())
        });
        Self {
            status: record.status,
            phase: record.divergence.map(|d| d.phase),
            value: if record.status == Status::Ok { value } else { None },
        }
    }
}

impl Boundary {
    /// The presets of the runs at each point: `None` runs the base scenario's preset.
    pub fn presets(&self) -> Vec<Option<Preset>> {
        match self {
            Boundary::Advantage { preset, over, .. } => vec![Some(*preset), Some(*over)],
            _ => vec![None],
        }
    }

    /// Runs per point.
    pub fn runs_per_point(&self) -> usize {
        self.presets().len()
    }

    /// The metric the label reads, if any.
    pub fn metric(&self) -> Option<&str> {
        match self {
            Boundary::Status | Boundary::Divergence { .. } => None,
            Boundary::Threshold { metric, .. } | Boundary::Advantage { metric, .. } => Some(metric),
        }
    }

    /// The label of a point from its runs' outcomes (in the order of [`Self::presets`]).
    pub fn label(&self, outcomes: &[Outcome]) -> bool {
        match self {
            Boundary::Status => outcomes[0].status == Status::Ok,
            Boundary::Divergence { phase } => outcomes[0].phase != Some(*phase),
            Boundary::Threshold { bound, below, .. } => {
                outcomes[0].value.is_some_and(|v| if *below { v < *bound } else { v > *bound })
            }
            Boundary::Advantage { metric, .. } => {
                let better = direction(metric).unwrap_or(Direction::Lower);
                match (outcomes[0].value, outcomes[1].value) {
                    (Some(a), Some(b)) => better.better(a, b),
                    (Some(_), None) => true,
                    (None, _) => false,
                }
            }
        }
    }

    /// The names of the two sides: (inside, outside).
    pub fn sides(&self) -> (String, String) {
        match self {
            Boundary::Status => ("ok".into(), "diverged".into()),
            Boundary::Divergence { phase } => {
                (format!("no {} divergence", phase.as_str()), format!("diverged ({})", phase.as_str()))
            }
            Boundary::Threshold { metric, bound, below: true } => {
                (format!("{metric} < {bound}"), format!("{metric} ≥ {bound}"))
            }
            Boundary::Threshold { metric, bound, below: false } => {
                (format!("{metric} > {bound}"), format!("{metric} ≤ {bound}"))
            }
            Boundary::Advantage { preset, over, .. } => {
                (format!("{} better", preset.name()), format!("{} better", over.name()))
            }
        }
    }

    /// One line describing the boundary.
    pub fn describe(&self) -> String {
        match self {
            Boundary::Status => "status: ok ↔ diverged (or failed, timeout)".into(),
            Boundary::Divergence { phase } => format!("divergence in the {} phase", phase.as_str()),
            Boundary::Threshold { metric, bound, below } => {
                format!("threshold: {metric} {} {bound}", if *below { "<" } else { ">" })
            }
            Boundary::Advantage { metric, preset, over } => {
                format!("advantage: {metric} of {} better than of {}", preset.name(), over.name())
            }
        }
    }
}

/// A problem with a search's definition.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExploreError {
    /// Too few or too many axes.
    #[error("expected 1 to {MAX_AXES} axes, got {0}")]
    Axes(usize),
    /// A bad axis.
    #[error("axis `{path}`: {why}")]
    Axis {
        /// The axis.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// A bad lattice.
    #[error("{0}")]
    Lattice(String),
}

/// The finest lattice of a search and the values at its nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Lattice {
    /// The axes.
    pub axes: Vec<Axis>,
    /// Nodes per axis of the initial grid.
    pub initial: usize,
    /// Refinement levels.
    pub levels: u32,
    /// Nodes per axis of the finest lattice.
    pub n: usize,
    values: Vec<Vec<f64>>,
}

/// Integer coordinates of a node (unused axes are 0).
pub type Coords = [u32; MAX_AXES];

impl Lattice {
    /// The lattice of `axes` with `initial` nodes per axis refined `levels` times.
    pub fn new(axes: Vec<Axis>, initial: usize, levels: u32) -> Result<Self, ExploreError> {
        if axes.is_empty() || axes.len() > MAX_AXES {
            return Err(ExploreError::Axes(axes.len()));
        }
        if initial < 2 {
            return Err(ExploreError::Lattice(format!("initial: expected at least 2 nodes per axis, got {initial}")));
        }
        let n = 2u64
            .checked_pow(levels)
            .and_then(|f| f.checked_mul(initial as u64 - 1))
            .and_then(|m| m.checked_add(1))
            .filter(|&n| n.checked_pow(axes.len() as u32).is_some_and(|t| t <= MAX_NODES))
            .ok_or_else(|| {
                ExploreError::Lattice(format!(
                    "initial = {initial} with levels = {levels} on {} axes: the finest lattice has more than {MAX_NODES} nodes",
                    axes.len()
                ))
            })? as usize;
        let mut values = Vec::with_capacity(axes.len());
        for (k, a) in axes.iter().enumerate() {
            let why = |why: String| ExploreError::Axis { path: a.path.path(), why };
            // A vector written whole and one of its elements would set one value twice.
            if let Some(other) = axes[..k].iter().find(|b| b.path.overlaps(&a.path)) {
                return Err(why(if other.path == a.path {
                    "given twice".into()
                } else {
                    format!("also set by the axis `{}`; set each parameter in one place", other.path.path())
                }));
            }
            if !(a.low.is_finite() && a.high.is_finite() && a.low < a.high) {
                return Err(why(format!("expected finite ends with low < high, got [{}, {}]", a.low, a.high)));
            }
            let v = if a.log { logspace(a.low, a.high, n) } else { linspace(a.low, a.high, n) };
            values.push(v.map_err(|e| why(e.to_string()))?.into_iter().map(as_written).collect());
        }
        Ok(Self { axes, initial, levels, n, values })
    }

    /// The number of axes.
    pub fn dims(&self) -> usize {
        self.axes.len()
    }

    /// Nodes of the finest lattice: the runs per preset of a dense grid of the same
    /// resolution.
    pub fn node_count(&self) -> u64 {
        (self.n as u64).pow(self.dims() as u32)
    }

    /// The id of a node.
    pub fn id(&self, c: &Coords) -> u64 {
        (0..self.dims()).rev().fold(0u64, |id, k| id * self.n as u64 + u64::from(c[k]))
    }

    /// The coordinates of a node id.
    pub fn coords(&self, mut id: u64) -> Coords {
        let mut c = [0; MAX_AXES];
        for ck in c.iter_mut().take(self.dims()) {
            *ck = (id % self.n as u64) as u32;
            id /= self.n as u64;
        }
        c
    }

    /// The value of axis `k` at coordinate `i`.
    pub fn value(&self, k: usize, i: u32) -> f64 {
        self.values[k][i as usize]
    }

    /// The coordinate of axis `k` whose value is `v` (to rounding), if any.
    pub fn coordinate(&self, k: usize, v: f64) -> Option<u32> {
        let a = &self.axes[k];
        let t = if a.log { (v / a.low).ln() / (a.high / a.low).ln() } else { (v - a.low) / (a.high - a.low) };
        let i = (t * (self.n - 1) as f64).round();
        (i >= 0.0 && i < self.n as f64 && (self.values[k][i as usize] - v).abs() <= 1e-9 * (a.high - a.low).abs())
            .then_some(i as u32)
    }

    /// The side of a cell of `level`, in lattice steps.
    pub fn side(&self, level: u32) -> u32 {
        1 << (self.levels - level)
    }

    /// The scenario of the run at node `c` with `preset` (or the base's).
    pub fn scenario(&self, base: &Scenario, c: &Coords, preset: Option<Preset>) -> Result<Scenario, ScenarioError> {
        let mut overrides: Vec<(ParamRef, ParamValue)> =
            self.axes.iter().enumerate().map(|(k, a)| (a.path, ParamValue::Real(self.value(k, c[k])))).collect();
        if let Some(p) = preset {
            overrides.extend(wmr_scenario::scenario::parse_overrides(&[format!("preset={}", p.name())])?);
        }
        base.with(&overrides)
    }

    /// The nodes of a cell of `level` at `corner` subdivided `split` times per axis
    /// (`split = 1`: its corners; `2`: its children's corners), as ids.
    fn cell_nodes(&self, corner: &Coords, level: u32, split: u32, out: &mut Vec<u64>) {
        let step = self.side(level) / split;
        let per = split as usize + 1;
        for m in 0..per.pow(self.dims() as u32) {
            let mut c = *corner;
            let mut rest = m;
            for ck in c.iter_mut().take(self.dims()) {
                *ck += (rest % per) as u32 * step;
                rest /= per;
            }
            out.push(self.id(&c));
        }
    }

    /// The corners of every cell of `level` that share a face, an edge or a corner with
    /// the cell at `corner` (inside the lattice).
    fn neighbours(&self, corner: &Coords, level: u32) -> Vec<Coords> {
        let s = self.side(level) as i64;
        let top = (self.n - 1) as i64;
        let mut out = Vec::new();
        for m in 0..3usize.pow(self.dims() as u32) {
            let mut c = *corner;
            let mut rest = m;
            let mut inside = true;
            let mut moved = false;
            for ck in c.iter_mut().take(self.dims()) {
                let delta = (rest % 3) as i64 - 1;
                rest /= 3;
                let v = i64::from(*ck) + delta * s;
                moved |= delta != 0;
                inside &= v >= 0 && v + s <= top;
                *ck = v.max(0) as u32;
            }
            if inside && moved {
                out.push(c);
            }
        }
        out
    }
}

/// The definition of a search.
#[derive(Debug, Clone, PartialEq)]
pub struct Search {
    /// The finest lattice.
    pub lattice: Lattice,
    /// The boundary.
    pub boundary: Boundary,
    /// Also refine the cells touching a crossed cell.
    pub halo: bool,
    /// The most runs.
    pub budget: usize,
}

/// Why a search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The finest level was reached.
    Resolution,
    /// No cell of the last level is crossed: there is no boundary at this resolution.
    NoBoundary,
    /// The next generation would have exceeded the budget.
    Budget {
        /// The runs the next generation needed.
        needed: usize,
    },
}

impl Stop {
    /// How the stop is described.
    pub fn describe(&self) -> String {
        match self {
            Stop::Resolution => "the finest level was reached".into(),
            Stop::NoBoundary => "no cell is crossed by the boundary".into(),
            Stop::Budget { needed } => format!("the next generation needs {needed} more runs than the budget allows"),
        }
    }

    /// A short name for manifests.
    pub fn name(&self) -> &'static str {
        match self {
            Stop::Resolution => "resolution",
            Stop::NoBoundary => "no-boundary",
            Stop::Budget { .. } => "budget",
        }
    }
}

/// One generation to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct Generation {
    /// Its number (0 for the initial grid).
    pub number: u32,
    /// The new nodes, by increasing id.
    pub nodes: Vec<u64>,
    /// The index of its first run.
    pub first_run: usize,
    /// The cells of the previous level refined to make it (0 for the initial grid).
    pub refined: usize,
}

/// The state of a search: labels known so far and the cells of the current level.
#[derive(Debug, Clone)]
pub struct Explorer {
    search: Search,
    labels: HashMap<u64, bool>,
    /// Lower corners of the cells of `level` (the children of the last refined cells).
    cells: Vec<Coords>,
    level: u32,
    runs: usize,
    generations: u32,
    stop: Option<Stop>,
}

impl Explorer {
    /// A search about to evaluate its initial grid; refuses an initial grid above the
    /// budget.
    pub fn new(search: Search) -> Result<Self, ExploreError> {
        let needed = (search.lattice.initial.pow(search.lattice.dims() as u32)) * search.boundary.runs_per_point();
        if needed > search.budget {
            return Err(ExploreError::Lattice(format!(
                "budget = {}: the initial grid alone needs {needed} runs",
                search.budget
            )));
        }
        Ok(Self { search, labels: HashMap::new(), cells: Vec::new(), level: 0, runs: 0, generations: 0, stop: None })
    }

    /// The definition.
    pub fn search(&self) -> &Search {
        &self.search
    }

    /// The labels known so far, by node id.
    pub fn labels(&self) -> &HashMap<u64, bool> {
        &self.labels
    }

    /// Runs handed out so far.
    pub fn runs(&self) -> usize {
        self.runs
    }

    /// Generations handed out so far.
    pub fn generations(&self) -> u32 {
        self.generations
    }

    /// Why the search stopped, once it has.
    pub fn stopped(&self) -> Option<Stop> {
        self.stop
    }

    /// Records the label of an evaluated node.
    pub fn record(&mut self, node: u64, label: bool) {
        self.labels.insert(node, label);
    }

    /// The next generation, once every node of the previous one has been recorded;
    /// `None` when the search is over (see [`Self::stopped`]).
    pub fn next_generation(&mut self) -> Option<Generation> {
        if self.stop.is_some() {
            return None;
        }
        let lattice = &self.search.lattice;
        let d = lattice.dims();
        let per_point = self.search.boundary.runs_per_point();
        if self.generations == 0 {
            let mut nodes = Vec::new();
            let s = lattice.side(0);
            let mut corner: Coords = [0; MAX_AXES];
            for m in 0..lattice.initial.pow(d as u32) {
                let mut rest = m;
                for ck in corner.iter_mut().take(d) {
                    *ck = (rest % lattice.initial) as u32 * s;
                    rest /= lattice.initial;
                }
                nodes.push(lattice.id(&corner));
            }
            nodes.sort_unstable();
            self.cells = cells_of_grid(lattice, 0);
            return Some(self.hand_out(nodes, 0));
        }
        if self.level >= lattice.levels {
            self.stop = Some(Stop::Resolution);
            return None;
        }
        let label = |id: u64| self.labels.get(&id).copied();
        let mut corners = Vec::new();
        let crossed: Vec<Coords> = self
            .cells
            .iter()
            .filter(|cell| {
                corners.clear();
                lattice.cell_nodes(cell, self.level, 1, &mut corners);
                let first = label(corners[0]);
                corners.iter().any(|&c| label(c) != first)
            })
            .copied()
            .collect();
        if crossed.is_empty() {
            self.stop = Some(Stop::NoBoundary);
            return None;
        }
        let mut refine: Vec<Coords> = crossed.clone();
        if self.search.halo {
            let mut set: HashSet<Coords> = crossed.iter().copied().collect();
            for c in &crossed {
                for nb in lattice.neighbours(c, self.level) {
                    if set.insert(nb) {
                        refine.push(nb);
                    }
                }
            }
        }
        refine.sort_unstable_by_key(|c| lattice.id(c));
        let mut nodes = Vec::new();
        for cell in &refine {
            lattice.cell_nodes(cell, self.level, 2, &mut nodes);
        }
        nodes.sort_unstable();
        nodes.dedup();
        nodes.retain(|id| !self.labels.contains_key(id));
        let needed = nodes.len() * per_point;
        if self.runs + needed > self.search.budget {
            self.stop = Some(Stop::Budget { needed: self.runs + needed - self.search.budget });
            return None;
        }
        let half = lattice.side(self.level + 1);
        let mut children: Vec<Coords> = Vec::with_capacity(refine.len() << d);
        for cell in &refine {
            for m in 0..(1usize << d) {
                let mut c = *cell;
                for (k, ck) in c.iter_mut().enumerate().take(d) {
                    *ck += ((m >> k) & 1) as u32 * half;
                }
                children.push(c);
            }
        }
        children.sort_unstable_by_key(|c| lattice.id(c));
        children.dedup();
        self.cells = children;
        self.level += 1;
        let refined = refine.len();
        Some(self.hand_out(nodes, refined))
    }

    fn hand_out(&mut self, nodes: Vec<u64>, refined: usize) -> Generation {
        let generation = Generation { number: self.generations, first_run: self.runs, nodes, refined };
        self.runs += generation.nodes.len() * self.search.boundary.runs_per_point();
        self.generations += 1;
        generation
    }

    /// The map of what is known so far.
    pub fn map(&self) -> BoundaryMap {
        BoundaryMap::new(self.search.lattice.clone(), self.labels.clone())
    }
}

/// The lower corners of every cell of `level`.
fn cells_of_grid(lattice: &Lattice, level: u32) -> Vec<Coords> {
    let s = lattice.side(level);
    let per = (lattice.n - 1) / s as usize;
    let d = lattice.dims();
    (0..per.pow(d as u32))
        .map(|m| {
            let mut c: Coords = [0; MAX_AXES];
            let mut rest = m;
            for ck in c.iter_mut().take(d) {
                *ck = (rest % per) as u32 * s;
                rest /= per;
            }
            c
        })
        .collect()
}

/// What a search found: a label at every point of its box (see the
/// [module documentation](self)).
#[derive(Debug, Clone)]
pub struct BoundaryMap {
    /// The lattice.
    pub lattice: Lattice,
    /// Labels of the evaluated nodes, by id.
    pub labels: HashMap<u64, bool>,
}

/// How two maps of one box disagree.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Agreement {
    /// Nodes of the finer lattice compared.
    pub nodes: u64,
    /// Nodes whose labels differ.
    pub differing: u64,
    /// The largest distance from a boundary node of either map to the nearest boundary
    /// node of the other, in steps of the finer lattice (0 when the boundaries are the
    /// same; infinite when only one map has a boundary).
    pub hausdorff_steps: f64,
    /// Steps of the finer lattice per axis (`n − 1`): a distance in steps over this is
    /// a fraction of the axis range.
    pub steps_per_axis: u64,
}

impl BoundaryMap {
    /// The map of the labelled nodes of `lattice`.
    pub fn new(lattice: Lattice, labels: HashMap<u64, bool>) -> Self {
        Self { lattice, labels }
    }

    /// The label at a point given by real lattice coordinates (each in `[0, n − 1]`).
    pub fn label_at(&self, x: &[f64]) -> Option<bool> {
        let lattice = &self.lattice;
        let d = lattice.dims();
        let top = (lattice.n - 1) as f64;
        let mut corners = Vec::with_capacity(1 << d);
        for level in 0..=lattice.levels {
            let s = lattice.side(level);
            let sf = f64::from(s);
            let mut corner: Coords = [0; MAX_AXES];
            let mut exact: Coords = [0; MAX_AXES];
            let mut on_node = true;
            for k in 0..d {
                let xk = x[k].clamp(0.0, top);
                let base = ((xk / sf).floor() * sf).min(top - sf);
                corner[k] = base as u32;
                let r = xk.round();
                on_node &= (xk - r).abs() < 1e-9;
                exact[k] = r as u32;
            }
            if on_node && let Some(&l) = self.labels.get(&lattice.id(&exact)) {
                return Some(l);
            }
            // A refined cell has its centre evaluated: go down.
            if level < lattice.levels {
                let mut centre = corner;
                for ck in centre.iter_mut().take(d) {
                    *ck += s / 2;
                }
                if self.labels.contains_key(&lattice.id(&centre)) {
                    continue;
                }
            }
            corners.clear();
            lattice.cell_nodes(&corner, level, 1, &mut corners);
            let known: Vec<(u64, bool)> =
                corners.iter().filter_map(|&id| self.labels.get(&id).map(|&l| (id, l))).collect();
            let first = known.first()?.1;
            if known.iter().all(|&(_, l)| l == first) {
                return Some(first);
            }
            let distance = |id: u64| {
                let c = lattice.coords(id);
                (0..d).map(|k| (f64::from(c[k]) - x[k]).powi(2)).sum::<f64>()
            };
            return known
                .iter()
                .min_by(|a, b| distance(a.0).total_cmp(&distance(b.0)).then(a.0.cmp(&b.0)))
                .map(|&(_, l)| l);
        }
        None
    }

    /// The labels at every node of a lattice of `n` nodes per axis over the same box
    /// (`n − 1` a multiple or a divisor of this map's `n − 1`), by node id of that
    /// lattice; `None` where nothing is known.
    pub fn labels_on(&self, n: usize) -> Vec<Option<bool>> {
        let d = self.lattice.dims();
        let scale = (self.lattice.n - 1) as f64 / (n - 1) as f64;
        (0..n.pow(d as u32))
            .map(|id| {
                let mut x = [0.0; MAX_AXES];
                let mut rest = id;
                for xk in x.iter_mut().take(d) {
                    *xk = (rest % n) as f64 * scale;
                    rest /= n;
                }
                self.label_at(&x[..d])
            })
            .collect()
    }

    /// The crossings along axis `k`: for every line of the lattice parallel to it, the
    /// pairs of neighbouring nodes whose labels differ, as (the other coordinates, the
    /// lower coordinate on axis `k`, the label there).
    pub fn crossings(&self, k: usize) -> Vec<(Coords, u32, bool)> {
        self.crossings_in(&self.labels_on(self.lattice.n), k)
    }

    /// [`Self::crossings`] from the labels on this map's own lattice (`labels_on(n)`),
    /// computed once for every axis.
    pub fn crossings_in(&self, grid: &[Option<bool>], k: usize) -> Vec<(Coords, u32, bool)> {
        let n = self.lattice.n;
        let mut out = Vec::new();
        for id in 0..grid.len() as u64 {
            let c = self.lattice.coords(id);
            if c[k] as usize + 1 >= n {
                continue;
            }
            let mut next = c;
            next[k] += 1;
            if let (Some(a), Some(b)) = (grid[id as usize], grid[self.lattice.id(&next) as usize])
                && a != b
            {
                out.push((c, c[k], a));
            }
        }
        out
    }
}

/// Whether a node of a grid of `n` per axis in `d` dimensions is on its map's boundary
/// (has an axis neighbour with another label).
fn boundary_nodes(grid: &[Option<bool>], n: usize, d: usize) -> Vec<usize> {
    let strides: Vec<usize> = (0..d).map(|k| n.pow(k as u32)).collect();
    (0..grid.len())
        .filter(|&id| {
            let Some(l) = grid[id] else { return false };
            (0..d).any(|k| {
                let ck = (id / strides[k]) % n;
                (ck > 0 && grid[id - strides[k]].is_some_and(|m| m != l))
                    || (ck + 1 < n && grid[id + strides[k]].is_some_and(|m| m != l))
            })
        })
        .collect()
}

/// Chebyshev distance (in nodes) from every node to the nearest of `sources`.
fn distances(sources: &[usize], n: usize, d: usize) -> Vec<u32> {
    let total = n.pow(d as u32);
    let mut dist = vec![u32::MAX; total];
    let mut queue = VecDeque::new();
    for &s in sources {
        dist[s] = 0;
        queue.push_back(s);
    }
    let strides: Vec<usize> = (0..d).map(|k| n.pow(k as u32)).collect();
    while let Some(id) = queue.pop_front() {
        let c: Vec<usize> = (0..d).map(|k| (id / strides[k]) % n).collect();
        for m in 0..3usize.pow(d as u32) {
            let mut rest = m;
            let mut next = 0usize;
            let mut inside = true;
            for k in 0..d {
                let v = c[k] as i64 + (rest % 3) as i64 - 1;
                rest /= 3;
                inside &= v >= 0 && v < n as i64;
                next += v.max(0) as usize * strides[k];
            }
            if inside && dist[next] == u32::MAX {
                dist[next] = dist[id] + 1;
                queue.push_back(next);
            }
        }
    }
    dist
}

/// How far maps `a` and `b` of the same box disagree, on the finer of their lattices
/// (whose `n − 1` must be a multiple of the other's).
pub fn compare(a: &BoundaryMap, b: &BoundaryMap) -> Result<Agreement, ExploreError> {
    let (la, lb) = (&a.lattice, &b.lattice);
    let same_axes = la.dims() == lb.dims()
        && la
            .axes
            .iter()
            .zip(&lb.axes)
            .all(|(x, y)| x.path == y.path && x.low == y.low && x.high == y.high && x.log == y.log);
    if !same_axes {
        return Err(ExploreError::Lattice("the two searches are over different axes or ranges".into()));
    }
    let n = la.n.max(lb.n);
    if (n - 1) % (la.n.min(lb.n) - 1) != 0 {
        return Err(ExploreError::Lattice(format!("lattices of {} and {} nodes per axis are not nested", la.n, lb.n)));
    }
    let d = la.dims();
    let ga = a.labels_on(n);
    let gb = b.labels_on(n);
    let differing = ga.iter().zip(&gb).filter(|(x, y)| x != y).count() as u64;
    let (ba, bb) = (boundary_nodes(&ga, n, d), boundary_nodes(&gb, n, d));
    let hausdorff_steps = match (ba.is_empty(), bb.is_empty()) {
        (true, true) => 0.0,
        (true, false) | (false, true) => f64::INFINITY,
        (false, false) => {
            let (da, db) = (distances(&ba, n, d), distances(&bb, n, d));
            let one = bb.iter().map(|&i| da[i]).max().unwrap_or(0);
            let two = ba.iter().map(|&i| db[i]).max().unwrap_or(0);
            f64::from(one.max(two))
        }
    };
    Ok(Agreement { nodes: ga.len() as u64, differing, hausdorff_steps, steps_per_axis: (n - 1) as u64 })
}

/// The runs of one generation, for [`crate::run::execute::execute_runs`]: position `p` is
/// node `nodes[p / r]` with the `p % r`-th preset of the boundary (`r` runs per point),
/// and has run index `first_run + p`.
pub struct GenerationRuns<'a> {
    /// The search.
    pub search: &'a Search,
    /// The scenario every run starts from.
    pub base: &'a Scenario,
    /// The generation.
    pub generation: &'a Generation,
    /// The table's parameter columns.
    pub columns: &'a [ParamColumn],
    /// Records of the runs simulated so far, by run id: a scenario met again (an
    /// integral controller, which ignores α and ε, at every point of an advantage
    /// search) is copied rather than simulated again. Simulation is deterministic, so
    /// the row is the same either way.
    pub cache: Option<&'a std::sync::Mutex<HashMap<String, RunRecord>>>,
}

impl GenerationRuns<'_> {
    /// The node, preset and run index of a position.
    pub fn at(&self, position: usize) -> (u64, Option<Preset>, u64) {
        let presets = self.search.boundary.presets();
        let r = presets.len();
        (self.generation.nodes[position / r], presets[position % r], (self.generation.first_run + position) as u64)
    }

    /// The scenario of a position.
    pub fn scenario(&self, position: usize) -> Result<Scenario, ScenarioError> {
        let (node, preset, _) = self.at(position);
        self.search.lattice.scenario(self.base, &self.search.lattice.coords(node), preset)
    }
}

impl Runs for GenerationRuns<'_> {
    fn len(&self) -> usize {
        self.generation.nodes.len() * self.search.boundary.runs_per_point()
    }

    fn run(&self, position: usize, workspace: &mut Workspace, limits: Limits<'_>) -> Option<ResultRow> {
        let (node, preset, index) = self.at(position);
        let block = preset.unwrap_or(self.base.preset).name().into_owned();
        let (run_id, preset, trajectory, params, record) = match self.scenario(position) {
            Ok(s) => {
                let id = s.run_id();
                let cached = self.cache.and_then(|c| c.lock().ok()?.get(&id).cloned());
                let record = match cached {
                    Some(record) => record,
                    None => {
                        let record = simulate_within(&s, workspace, &mut NoProbe, limits)?;
                        if let Some(c) = self.cache
                            && let Ok(mut c) = c.lock()
                        {
                            c.insert(id, record.clone());
                        }
                        record
                    }
                };
                let params = self.columns.iter().map(|c| c.extract(&s)).collect();
                (s.run_id(), s.preset.name().into_owned(), s.trajectory.name().into_owned(), params, record)
            }
            Err(e) => (
                String::new(),
                String::new(),
                String::new(),
                self.columns.iter().map(ParamColumn::null).collect(),
                RunRecord::failed(e.to_string()),
            ),
        };
        Some(ResultRow {
            index,
            run_id,
            block,
            replicate: 0,
            design_role: None,
            // The lattice node: an integral controller's row does not show α and ε.
            design_sample: Some(u32::try_from(node).expect("node ids fit in u32 (MAX_NODES)")),
            generation: Some(self.generation.number),
            evaluation: Some(position as u32),
            preset,
            trajectory,
            params,
            record,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(path: &str, low: f64, high: f64) -> Axis {
        Axis { path: ParamRef::parse(path).unwrap(), low, high, log: false }
    }

    fn plane(initial: usize, levels: u32) -> Lattice {
        Lattice::new(vec![axis("surface.alpha", 0.0, 1.0), axis("surface.epsilon", 0.0, 2.0)], initial, levels).unwrap()
    }

    /// Runs a search against a label function of the axis values.
    fn run(search: Search, f: impl Fn(&[f64]) -> bool) -> Explorer {
        let mut explorer = Explorer::new(search).unwrap();
        while let Some(g) = explorer.next_generation() {
            for &id in &g.nodes {
                let c = explorer.search().lattice.coords(id);
                let l = &explorer.search().lattice;
                let x: Vec<f64> = (0..l.dims()).map(|k| l.value(k, c[k])).collect();
                let label = f(&x);
                explorer.record(id, label);
            }
        }
        explorer
    }

    fn disc(x: &[f64]) -> bool {
        (x[0] - 0.4).powi(2) + ((x[1] - 1.1) / 2.0).powi(2) < 0.3f64.powi(2)
    }

    #[test]
    fn the_lattice_names_nodes_and_values() {
        let l = plane(9, 5);
        assert_eq!(l.n, 257);
        assert_eq!(l.node_count(), 257 * 257);
        let c = [3, 200, 0];
        assert_eq!(l.coords(l.id(&c)), c);
        assert_eq!(l.value(0, 128), 0.5);
        assert_eq!(l.value(1, 256), 2.0);
        assert_eq!(l.coordinate(1, l.value(1, 77)), Some(77));
        assert_eq!(l.coordinate(0, 0.5001), None);
        let log = Lattice::new(vec![Axis { log: true, ..axis("surface.lambda", 1.0, 100.0) }], 3, 1).unwrap();
        assert_eq!((0..5).map(|i| log.value(0, i)).collect::<Vec<_>>()[2], 10.0);
        assert_eq!(log.coordinate(0, 10.0), Some(2));
        assert!(Lattice::new(vec![], 3, 1).is_err());
        assert!(Lattice::new(vec![axis("surface.alpha", 1.0, 0.0)], 3, 1).is_err());
        assert!(Lattice::new(vec![axis("surface.alpha", 0.0, 1.0), axis("surface.alpha", 0.0, 1.0)], 3, 1).is_err());
        assert!(Lattice::new(vec![axis("surface.alpha", 0.0, 1.0); 3], 3, 20).is_err());
    }

    #[test]
    fn refinement_finds_the_dense_grids_boundary_with_far_fewer_points() {
        let search = |initial, levels| Search {
            lattice: plane(initial, levels),
            boundary: Boundary::Status,
            halo: false,
            budget: usize::MAX,
        };
        let adaptive = run(search(9, 5), disc);
        assert_eq!(adaptive.stopped(), Some(Stop::Resolution));
        assert_eq!(adaptive.generations(), 6);
        let dense = run(search(257, 0), disc);
        assert_eq!(dense.runs(), 257 * 257);
        let agreement = compare(&adaptive.map(), &dense.map()).unwrap();
        assert_eq!(agreement.differing, 0, "{agreement:?}");
        assert_eq!(agreement.hausdorff_steps, 0.0);
        let ratio = dense.runs() as f64 / adaptive.runs() as f64;
        assert!(ratio > 10.0, "{} runs against {}", adaptive.runs(), dense.runs());
        // Every node of the dense grid gets the label of the disc from the adaptive map.
        let map = adaptive.map();
        let l = &map.lattice;
        for id in (0..l.node_count()).step_by(97) {
            let c = l.coords(id);
            let x = [l.value(0, c[0]), l.value(1, c[1])];
            assert_eq!(map.label_at(&[f64::from(c[0]), f64::from(c[1])]), Some(disc(&x)), "{c:?}");
        }
        // A dense grid of as many points as the refinement is far less accurate.
        let coarse = run(search(65, 0), disc);
        let rough = compare(&coarse.map(), &dense.map()).unwrap();
        assert!(rough.differing > 100 && rough.hausdorff_steps >= 2.0, "{rough:?}");
    }

    #[test]
    fn the_halo_catches_what_the_crossed_cells_miss_and_costs_more() {
        // A thin tongue: its tip enters the initial cells through one face only.
        let tongue = |x: &[f64]| disc(x) || ((x[1] - 1.1).abs() < 0.06 && x[0] < 0.9);
        let search = |halo| Search { lattice: plane(9, 4), boundary: Boundary::Status, halo, budget: usize::MAX };
        let dense = run(Search { lattice: plane(129, 0), ..search(false) }, tongue);
        let plain = run(search(false), tongue);
        let halo = run(search(true), tongue);
        let miss = compare(&plain.map(), &dense.map()).unwrap();
        let caught = compare(&halo.map(), &dense.map()).unwrap();
        assert!(halo.runs() > plain.runs());
        assert!(caught.differing < miss.differing, "{caught:?} {miss:?}");
    }

    #[test]
    fn the_budget_stops_between_generations() {
        let search = Search { lattice: plane(9, 5), boundary: Boundary::Status, halo: false, budget: 400 };
        let e = run(search.clone(), disc);
        assert!(matches!(e.stopped(), Some(Stop::Budget { .. })));
        assert!(e.runs() <= 400);
        let unlimited = run(Search { budget: usize::MAX, ..search.clone() }, disc);
        assert!(unlimited.runs() > 400);
        assert!(Explorer::new(Search { budget: 80, ..search.clone() }).is_err());
        // Nothing to refine.
        let none = run(search, |_| true);
        assert_eq!((none.stopped(), none.runs()), (Some(Stop::NoBoundary), 81));
    }

    #[test]
    fn one_and_three_axes() {
        let line = Lattice::new(vec![axis("surface.alpha", 0.0, 1.0)], 5, 6).unwrap();
        let e =
            run(Search { lattice: line, boundary: Boundary::Status, halo: false, budget: usize::MAX }, |x| x[0] < 0.3);
        // Bisection: 5 points, then 2 new points per level on the one crossed cell.
        assert_eq!(e.runs(), 5 + 6);
        let crossings = e.map().crossings(0);
        assert_eq!(crossings.len(), 1);
        let (_, i, inside) = crossings[0];
        let l = &e.search().lattice;
        assert!(inside && l.value(0, i) < 0.3 && l.value(0, i + 1) >= 0.3);
        let cube = Lattice::new(
            vec![axis("surface.alpha", 0.0, 1.0), axis("surface.epsilon", 0.0, 1.0), axis("fault.onset", 0.0, 1.0)],
            5,
            3,
        )
        .unwrap();
        let ball = |x: &[f64]| x.iter().map(|v| (v - 0.5).powi(2)).sum::<f64>() < 0.1;
        let s = Search { lattice: cube.clone(), boundary: Boundary::Status, halo: false, budget: usize::MAX };
        let adaptive = run(s.clone(), ball);
        let dense = run(Search { lattice: Lattice::new(cube.axes.clone(), 33, 0).unwrap(), ..s }, ball);
        let agreement = compare(&adaptive.map(), &dense.map()).unwrap();
        assert_eq!(agreement.differing, 0);
        assert!(dense.runs() > 3 * adaptive.runs(), "{} {}", adaptive.runs(), dense.runs());
        let (map, grid) = (adaptive.map(), adaptive.map().labels_on(33));
        assert!((0..3).all(|k| map.crossings_in(&grid, k) == dense.map().crossings(k)));
    }

    #[test]
    fn labels_follow_the_boundary() {
        let ok = Outcome { status: Status::Ok, phase: None, value: Some(0.02) };
        let bad = Outcome { status: Status::Diverged, phase: Some(Phase::StartUp), value: None };
        let late = Outcome { status: Status::Diverged, phase: Some(Phase::PostFault), value: None };
        let start_up = Boundary::Divergence { phase: Phase::StartUp };
        assert!(start_up.label(&[ok]) && !start_up.label(&[bad]) && start_up.label(&[late]));
        let post_fault = Boundary::Divergence { phase: Phase::PostFault };
        assert!(post_fault.label(&[ok]) && post_fault.label(&[bad]) && !post_fault.label(&[late]));
        assert!(Boundary::Status.label(&[ok]) && !Boundary::Status.label(&[bad]));
        let t = Boundary::Threshold { metric: "pos_err_max_post".into(), bound: 0.05, below: true };
        assert!(t.label(&[ok]) && !t.label(&[bad]));
        assert!(!t.label(&[Outcome { value: Some(0.05), ..ok }]));
        let a = Boundary::Advantage {
            metric: "ise_x_post".into(),
            preset: "fosmc-sta".parse().unwrap(),
            over: "ismc-sta".parse().unwrap(),
        };
        assert_eq!(a.runs_per_point(), 2);
        let worse = Outcome { value: Some(0.03), ..ok };
        assert!(a.label(&[ok, worse]) && !a.label(&[worse, ok]) && a.label(&[ok, bad]) && !a.label(&[bad, ok]));
    }
}

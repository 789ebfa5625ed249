//! An explore table read back: the search is rebuilt from the file text and flags its
//! manifest recorded (one definition, the same code), and the labels from its rows.

use std::collections::HashMap;
use std::path::Path;

use wmr_model::Named;

use super::file::{ExploreSpec, Overrides};
use super::{Boundary, BoundaryMap, Outcome};
use wmr_scenario::scenario::parse_overrides;
use wmr_scenario::simulation::{Phase, Status};
use wmr_store::table::ResultsTable;

/// What an explore table holds.
#[derive(Debug, Clone)]
pub struct Explored {
    /// The definition, as the search ran it.
    pub spec: ExploreSpec,
    /// The labels found.
    pub map: BoundaryMap,
    /// The generation of every labelled node, by node id.
    pub generation: HashMap<u64, u32>,
    /// Rows of the table.
    pub runs: usize,
    /// Why the search stopped (`resolution`, `no-boundary`, `budget`), if it finished.
    pub stop: Option<String>,
    /// Points and runs per generation.
    pub generations: Vec<(u32, usize, usize)>,
}

/// Reads an explore table; the error says why a table is not one.
pub fn read(table: &ResultsTable) -> Result<Explored, String> {
    let name = table.display_name();
    let Some(record) = table.manifest.explore() else {
        return Err(format!("{name}: not a table of `wmr explore`"));
    };
    let flags = record.flags;
    let overrides = Overrides {
        initial: flags.initial,
        levels: flags.levels,
        budget: flags.budget,
        halo: flags.halo,
        set: parse_overrides(&table.manifest.overrides).map_err(|e| format!("{name}: the recorded --set: {e}"))?,
    };
    let spec = ExploreSpec::parse(Path::new(&table.manifest.spec_file), &table.manifest.spec_text, &overrides)
        .map_err(|e| format!("{name}: its recorded explore file: {e}"))?;
    let lattice = &spec.search.lattice;
    let nodes =
        table.uint("design_sample").ok_or_else(|| format!("{name}: no design_sample column (the lattice node)"))?;
    if nodes.iter().any(Option::is_none) {
        return Err(format!(
            "{name}: rows without their lattice node (design_sample); run the search again with this build"
        ));
    }
    let boundary = &spec.search.boundary;
    let metric = boundary.metric().and_then(|m| table.float(m));
    let generations_column = table.uint("generation");
    let presets = boundary.presets();
    let mut outcomes: HashMap<u64, Vec<Option<Outcome>>> = HashMap::new();
    let mut generation = HashMap::new();
    for i in 0..table.len() {
        let Some(id) = nodes[i].filter(|&id| id < lattice.node_count()) else { continue };
        let status = Status::from_name(table.status(i)).unwrap_or(Status::Failed);
        let value = metric.and_then(|m| m[i]).filter(|v| v.is_finite() && status == Status::Ok);
        let slot = match boundary {
            Boundary::Advantage { preset, over, .. } => {
                let p = table.text_at("preset", i);
                if p == preset.name() {
                    0
                } else if p == over.name() {
                    1
                } else {
                    continue;
                }
            }
            _ => 0,
        };
        let phase = Phase::from_name(table.text_at("divergence_phase", i));
        outcomes.entry(id).or_insert_with(|| vec![None; presets.len()])[slot] = Some(Outcome { status, phase, value });
        if let Some(g) = generations_column.and_then(|g| g[i]) {
            generation.insert(id, g as u32);
        }
    }
    let labels = outcomes
        .into_iter()
        .filter_map(|(id, o)| {
            let o: Option<Vec<Outcome>> = o.into_iter().collect();
            Some((id, boundary.label(&o?)))
        })
        .collect();
    let generations = record.generations.iter().map(|g| (g.generation, g.points, g.runs)).collect();
    Ok(Explored {
        map: BoundaryMap::new(lattice.clone(), labels),
        generation,
        runs: table.len(),
        stop: record.stop.clone(),
        generations,
        spec,
    })
}

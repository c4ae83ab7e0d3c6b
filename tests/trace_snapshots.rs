//! The CPU tracer is deterministic: structured summaries of paper-hall's six views (ids per
//! layer, counts, a hash of each ID layer) are kept as insta snapshots.

mod common;

use std::collections::BTreeMap;

use mirrorvis::tracer::trace_frame;
use serde::Serialize;

#[derive(Serialize)]
struct LayerSummary {
    covered_pixels: usize,
    distinct_ids: usize,
    top_ids: Vec<(u32, usize)>,
    hash: String,
}

#[test]
fn paper_hall_views_id_summaries() {
    let w = common::world("paper-hall");
    let mut all = BTreeMap::new();
    for (name, v) in &w.scene.views {
        let cam = v.camera(160, 120, w.scene.near);
        let (frame, _) = trace_frame(&w, &cam, 3);
        let (again, _) = trace_frame(&w, &cam, 3);
        assert_eq!(frame, again, "tracer not deterministic on {name}");
        let layers: Vec<LayerSummary> = frame
            .ids
            .iter()
            .map(|ids| {
                let mut counts: BTreeMap<u32, usize> = BTreeMap::new();
                for &i in ids.iter().filter(|&&i| i != 0) {
                    *counts.entry(i).or_default() += 1;
                }
                let mut top: Vec<(u32, usize)> = counts.iter().map(|(k, v)| (*k, *v)).collect();
                top.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
                top.truncate(5);
                let bytes: Vec<u8> = ids.iter().flat_map(|i| i.to_le_bytes()).collect();
                LayerSummary {
                    covered_pixels: ids.iter().filter(|&&i| i != 0).count(),
                    distinct_ids: counts.len(),
                    top_ids: top,
                    hash: format!("{:016x}", xxhash_rust::xxh3::xxh3_64(&bytes)),
                }
            })
            .collect();
        all.insert(name.clone(), layers);
    }
    insta::assert_json_snapshot!("paper_hall_view_ids", all);
}

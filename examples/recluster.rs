//! Rewrites a PVS database's cluster size (a lookup parameter: the sets stay as baked), so one
//! bake can be verified at several cluster sizes (benches/README.md, the kitchen's cluster front).
//! `cargo run --release --example recluster -- IN.pvs OUT.pvs CLUSTER_POLYGONS`
fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 4 {
        eprintln!("usage: recluster IN.pvs OUT.pvs CLUSTER_POLYGONS");
        std::process::exit(2);
    }
    let run = || -> Result<(), String> {
        let input = std::path::Path::new(&a[1]);
        let bytes = std::fs::read(input).map_err(|e| format!("{}: {e}", a[1]))?;
        let mut db = mirrorvis::pvs::database::PvsDatabase::decode(&bytes, input).map_err(|e| e.to_string())?;
        db.header.params.cluster_polygons = a[3].parse().map_err(|e| format!("CLUSTER_POLYGONS '{}': {e}", a[3]))?;
        db.header.params.validate().map_err(|e| e.to_string())?;
        mirrorvis::util::write_atomic(std::path::Path::new(&a[2]), &db.encode()).map_err(|e| e.to_string())
    };
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

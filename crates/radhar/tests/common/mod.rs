//! What the episode tests share: the built-in scenarios and the default table.

use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use radhar::collision::CollisionTable;
use radhar::sim::{Episode, Scenario};

/// A built-in scenario, read from the Python package's scenario folder.
#[allow(dead_code)] // not every test binary reads scenarios
pub fn scenario(name: &str) -> Scenario {
    let file: PathBuf = [
        env!("CARGO_MANIFEST_DIR"),
        "../../bindings/python/python/radhar/scenarios",
        &format!("{name}.yaml"),
    ]
    .iter()
    .collect();
    Scenario::load(&file).unwrap_or_else(|e| panic!("{e}"))
}

/// The episodes' default table, built once per test binary.
pub fn table() -> Arc<CollisionTable> {
    static T: OnceLock<Arc<CollisionTable>> = OnceLock::new();
    T.get_or_init(|| Arc::new(Episode::default_table().unwrap()))
        .clone()
}

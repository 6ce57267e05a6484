//! Criterion benchmarks of the collision table (placeholder, filled below).
fn main() {}

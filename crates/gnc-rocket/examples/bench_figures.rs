//! Print the crate's bench figures as JSON lines: `cargo run --release -p gnc-rocket --example bench_figures`.
fn main() {
    for f in gnc_rocket::bench::figures() {
        println!("{} {}", f.name, serde_json::to_string(&f).unwrap_or_default());
    }
}

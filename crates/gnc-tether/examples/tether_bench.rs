//! Print the tether estimator bench figures: `cargo run --release -p gnc-tether --example tether_bench`.

fn main() {
    for f in gnc_tether::bench::figures() {
        println!("{:<32} median {:>9.3} {:?}  p99 {:?}", f.name, f.median, f.unit, f.p99);
    }
}

//! Runs the reference case at 120 km/h a number of times (for profilers).
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10);
    let case = rocs::case::Case::reference();
    let mut acc = 0.0;
    for _ in 0..n {
        acc += rocs::simulation::run(&case, 120.0)
            .unwrap()
            .summary
            .statistics
            .std;
    }
    println!("{acc}");
}

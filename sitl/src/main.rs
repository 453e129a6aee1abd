//! `sitl`: the plant process. For now it validates a scenario and prints its regimes.
fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1);
    let scenario = match path {
        Some(p) => sitl::Scenario::load(std::path::Path::new(&p))?,
        None => sitl::Scenario::default(),
    };
    for (t, i) in scenario.inertia_regimes() {
        println!("t >= {t} s: inertia {:?}", i.as_slice());
    }
    Ok(())
}

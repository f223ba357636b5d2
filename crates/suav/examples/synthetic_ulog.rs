//! Writes the synthetic fixed-wing PX4 log of the tests (`suav::mission::ulog::SyntheticFlight`:
//! a take-off, a cruise at 15 to 25 m/s with climbs and descents of a few degrees, a landing;
//! battery voltage and current logged) to the path given, to try `suav mission --ulog` end to
//! end. It is synthetic: the aircraft and its battery are the writer's, not a real flight.
//!
//! `cargo run --release -p suav --example synthetic_ulog -- flight.ulg [cruise_s]`

use suav::mission::ulog::{SyntheticFlight, write_synthetic_fixed_wing};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: synthetic_ulog OUT.ulg [cruise_s]")?;
    let cruise_s = match args.next() {
        Some(s) => s.parse::<f64>()?,
        None => SyntheticFlight::default().cruise_s,
    };
    let flight = SyntheticFlight {
        cruise_s,
        ..SyntheticFlight::default()
    };
    std::fs::write(&path, write_synthetic_fixed_wing(&flight))?;
    println!("wrote {path}: {:.0} s, synthetic", flight.duration_s());
    Ok(())
}

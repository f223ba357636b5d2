//! The `suav` command-line tool.

fn main() {
    println!("suav {}", env!("CARGO_PKG_VERSION"));
}

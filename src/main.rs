//! Thin binary: all work is in the library's `cli` module.

fn main() {
    std::process::exit(pietra::cli::main());
}

//! Prints the default `[scenario]`, `[world]` and `[reward]` sections as TOML.
//!
//! `cargo run -p traffic --example print_config`

fn main() {
    print!(
        "{}",
        traffic::config::TrafficConfig::default().to_toml_string()
    );
}

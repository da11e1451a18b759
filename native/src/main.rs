//! The `aaubot` binary: see `aaubot help` and the README.

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let code = aaubot_native::run(
        &args,
        &mut std::io::stdout().lock(),
        &mut std::io::stderr().lock(),
    );
    std::process::exit(code);
}

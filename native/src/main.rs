//! The `aaubot` binary: see `aaubot help` and the README.

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // Buffered: decoders write a line per frame (stdout is line-buffered otherwise).
    let mut out = std::io::BufWriter::with_capacity(64 * 1024, std::io::stdout().lock());
    let mut code = aaubot_native::run(&args, &mut out, &mut std::io::stderr().lock());
    if let Err(e) = std::io::Write::flush(&mut out) {
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            eprintln!("error: write failed: {e}");
            code = code.max(1);
        }
    }
    std::process::exit(code);
}

use clap::Parser;

fn main() {
    let cli = vib::cli::Cli::parse();
    // Deep models recurse in evaluation; give the pipeline a generous stack.
    let code = std::thread::Builder::new()
        .stack_size(64 * 1024 * 1024)
        .spawn(move || vib::cli::main_with(cli))
        .ok()
        .and_then(|h| h.join().ok())
        .unwrap_or(vib::cli::exit::USAGE);
    std::process::exit(code);
}

fn main() -> std::process::ExitCode {
    liquidlight::cli::main(std::env::args_os())
}

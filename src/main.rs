fn main() -> std::process::ExitCode {
    // `liquidlight check … | head`: a closed pipe ends the process quietly, as it does other
    // command-line tools, instead of failing the next write.
    #[cfg(unix)]
    // SAFETY: restoring the default action of one signal before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    liquidlight::cli::main(std::env::args_os())
}

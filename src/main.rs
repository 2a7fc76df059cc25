fn main() {
    // Like other Unix tools, stop quietly when the reader of stdout goes away (`rbc ... | head`)
    // instead of panicking on the failed write: restore the default action of SIGPIPE, which
    // Rust's runtime sets to ignore.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    if let Err(e) = rbc::cli::main() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

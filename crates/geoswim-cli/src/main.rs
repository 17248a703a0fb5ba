//! `geoswim`: the command-line tool of geoswim (see the `geoswim_cli` library).

/// mimalloc instead of the system allocator: the per-shape buffers of the model evaluation
/// made glibc's malloc/free about a fifth of a diagnosis's CPU time.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    geoswim_cli::run_from_args()
}

//! `geoswim`: the command-line tool of geoswim (see the `geoswim_cli` library).

fn main() -> std::process::ExitCode {
    geoswim_cli::run_from_args()
}

//! The command tree. Doc comments are the `--help` texts.

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

use crate::commands::{
    animate::AnimateCommand, connection::ConnectionCommand, convert::ConvertCommand,
    coords::CoordsCommand, demo::DemoCommand, diagnose::DiagnoseCommand,
    empirical::EmpiricalCommand, man::ManCommand, optimize::OptimizeCommand,
    shape_space::ShapeSpaceCommand, simulate::SimulateCommand, sweep::SweepCommand,
    synth::SynthCommand,
};

/// geoswim: geometric mechanics of drag-dominated swimmers.
///
/// Conventions: xi = -A(alpha) alpha_dot (rows x, y, theta; columns shape
/// variables), body lengths and radians. JSON goes to stdout with --json,
/// messages to stderr, files to --out DIR.
#[derive(Debug, Parser)]
#[command(
    name = "geoswim",
    version,
    about,
    long_about,
    after_help = "Exit codes: 0 success, 1 failure (bad input or data), 2 usage error. \
                  More with --help.",
    after_long_help = crate::errors::EXIT_CODES_HELP
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Local connection A, power metric M and constraint curvature at a shape or on a grid.
    ///
    /// Examples:
    ///   geoswim connection --system purcell --at 0.5,-0.3 --json
    ///   geoswim connection --system serpenoid --grid 41 --out out/serpenoid
    #[command(verbatim_doc_comment)]
    Connection(ConnectionCommand),
    /// Constraint curvature function DA = -(dA2/da1 - dA1/da2) + [A1, A2], at a shape or on a grid.
    ///
    /// A small counter-clockwise loop of radius eps around alpha moves the body by
    /// pi eps^2 DA(alpha). Examples:
    ///   geoswim ccf --system piecewise --at 0,0 --json
    ///   geoswim ccf --system purcell --coords optimal --grid 41 --out out/purcell-ccf
    #[command(verbatim_doc_comment)]
    Ccf(ConnectionCommand),
    /// Minimum-perturbation coordinates beta(alpha): nodal fields, plots and their effect on A.
    ///
    /// Example:
    ///   geoswim coords --system purcell --coords-nodes 41 --out out/purcell-coords
    #[command(verbatim_doc_comment)]
    Coords(CoordsCommand),
    /// The shape-space icon figure: small bodies drawn at a grid of shapes.
    ///
    /// Example:
    ///   geoswim shape-space --system purcell --out out/purcell-shapes
    #[command(verbatim_doc_comment)]
    ShapeSpace(ShapeSpaceCommand),
    /// Simulate a gait: displacement, BVI, corrected BVI, cost, efficiency.
    ///
    /// Examples:
    ///   geoswim simulate --system purcell --gait circle --radius 1 --json
    ///   geoswim simulate --system serpenoid --gait ellipse --axes 6,3 --tilt 45 --out out/sim
    #[command(verbatim_doc_comment)]
    Simulate(SimulateCommand),
    /// Optimise a gait for efficiency or displacement along x, y or theta.
    ///
    /// Examples:
    ///   geoswim optimize --system purcell --objective efficiency --direction x --json
    ///   geoswim optimize --system serpenoid --direction theta --out out/turn
    #[command(verbatim_doc_comment)]
    Optimize(OptimizeCommand),
    /// Extensibility study: the most efficient gait as the elongation coefficient b grows.
    ///
    /// Examples:
    ///   geoswim sweep --out out/sweep
    ///   geoswim sweep --config sweep.toml --steps 5 --out out/sweep-small --json
    #[command(verbatim_doc_comment)]
    Sweep(SweepCommand),
    /// Convert a recording (Motive CSV, Vicon CSV, C3D, TRC, tidy or wide CSV, MCAP) to a geoswim log.
    ///
    /// Examples:
    ///   geoswim convert take.csv take.mcap --rig rig.toml
    ///   geoswim convert trial.c3d trial.mcap --units mm --up z --json
    #[command(verbatim_doc_comment)]
    Convert(ConvertCommand),
    /// Simulate a robot and its motion capture: write the markers of a gait as a geoswim log.
    ///
    /// Examples:
    ///   geoswim synth --system piecewise --elongation quadratic:0.05 --gait lawnmower --extent 4 \
    ///       --lanes 33 --period 60 --periods 1 --noise-mm 0.3 --out lawnmower.mcap
    ///   geoswim synth --system piecewise --gait circle --radius 2 --out circle.mcap --truth truth.csv
    #[command(verbatim_doc_comment)]
    Synth(SynthCommand),
    /// The empirical local connection regressed from motion-capture logs (rcond-adaptive kNN).
    ///
    /// Examples:
    ///   geoswim empirical --data lawnmower.mcap --grid 15 --range -3.5,3.5 --out out/emp
    ///   geoswim empirical --data a.mcap b.mcap --system piecewise --holdout circle.mcap --out out/emp --json
    #[command(verbatim_doc_comment)]
    Empirical(EmpiricalCommand),
    /// Sim-to-real diagnosis: where the gap lies, which unmodelled effect causes it, how far it shrinks.
    ///
    /// Examples:
    ///   geoswim diagnose --system piecewise --data lawnmower.mcap circle.mcap ellipse.mcap --out out/diag
    ///   geoswim diagnose --system my_snake.toml --data run1.mcap run2.mcap --out out/diag --json
    #[command(verbatim_doc_comment)]
    Diagnose(DiagnoseCommand),
    /// Animate a swimmer executing a gait (GIF, optional SVG frames), or race two gaits.
    ///
    /// Examples:
    ///   geoswim animate --system piecewise --gait circle --radius 2 --periods 3 --out swim.gif
    ///   geoswim animate --system purcell --gait out/opt/gait.toml --race circle.toml --out race.gif
    #[command(verbatim_doc_comment)]
    Animate(AnimateCommand),
    /// Run the whole story on built-in data and write a folder with an index.html.
    ///
    /// The three presets' connection fields, CCFs, metric ellipses and shape spaces; an optimal
    /// gait of the piecewise swimmer with its trajectory and animation; a synthetic soft-snake
    /// robot (a withheld elongation) recorded as MCAP logs, its empirical connection, and the
    /// diagnosis that finds the elongation. About half a minute in a release build.
    ///
    /// Example:
    ///   geoswim demo --out geoswim-demo
    #[command(verbatim_doc_comment)]
    Demo(DemoCommand),
    /// Write the command-line reference docs/cli.md (and roff man pages) from this command tree.
    ///
    /// Examples:
    ///   geoswim man
    ///   geoswim man --out cli.md --roff man/man1
    ///   geoswim man --check
    #[command(verbatim_doc_comment)]
    Man(ManCommand),
}

impl Command {
    /// Runs the chosen subcommand.
    pub fn run(&self) -> anyhow::Result<()> {
        match self {
            Command::Connection(c) => c.run(),
            Command::Convert(c) => c.run(),
            Command::Synth(c) => c.run(),
            Command::Empirical(c) => c.run(),
            Command::Diagnose(c) => c.run(),
            Command::Demo(c) => c.run(),
            Command::Animate(c) => c.run(),
            Command::Coords(c) => c.run(),
            Command::ShapeSpace(c) => c.run(),
            Command::Ccf(c) => c.run_ccf(),
            Command::Simulate(c) => c.run(),
            Command::Optimize(c) => c.run(),
            Command::Sweep(c) => c.run(),
            Command::Man(c) => c.run(),
        }
    }
}

/// The command tree as parsed: [`Cli::command`] with every option that takes a value
/// accepting a leading minus (`--at -0.5,0.3`, `--center -1,0`, `--radius -1`, `--tilt -30`).
///
/// An option whose value is a comma list (value name with a `,`, e.g. `A1,A2`) takes any
/// value starting with `-` (clap's `allow_hyphen_values`); every other option takes a
/// value that reads as a negative number (`allow_negative_numbers`), so `--out --json`
/// is still a usage error. The range is then checked where the value is used.
pub fn command() -> clap::Command {
    fn negative_values(cmd: clap::Command) -> clap::Command {
        let cmd = cmd.mut_args(|a| {
            if a.is_positional() || !a.get_action().takes_values() {
                return a;
            }
            let list = a
                .get_value_names()
                .is_some_and(|names| names.iter().any(|n| n.as_str().contains(',')));
            if list {
                a.allow_hyphen_values(true)
            } else {
                a.allow_negative_numbers(true)
            }
        });
        let names: Vec<String> = cmd
            .get_subcommands()
            .map(|s| s.get_name().to_string())
            .collect();
        names
            .iter()
            .fold(cmd, |cmd, name| cmd.mut_subcommand(name, negative_values))
    }
    negative_values(Cli::command())
}

/// Parses `args` (the program name first) with [`command`]; a usage error is returned,
/// formatted as clap formats it.
pub fn try_parse_from<I, T>(args: I) -> Result<Cli, clap::Error>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let mut cmd = command();
    let mut matches = cmd.try_get_matches_from_mut(args)?;
    Cli::from_arg_matches_mut(&mut matches).map_err(|e| e.format(&mut cmd))
}

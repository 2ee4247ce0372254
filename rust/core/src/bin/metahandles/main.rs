//! `metahandles`: the command-line tool. Each subcommand lives in its own module; this file
//! only parses arguments and reports errors.

mod bench;
mod bench_fit;
mod bench_losses;
mod bench_nets;
mod bench_pull;
mod bench_render;
mod bench_sizes;
mod dataset_cmd;
mod eval_cmd;
mod fit_cmd;
mod frame_args;
mod handles_cmd;
mod heap;
mod load_split;
mod memory;
mod model_cmd;
mod npz;
mod orient_cmd;
mod preview_cmd;
mod progress;
mod train_cmd;
mod weights_cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "metahandles", version, about = "Learned meta-handles for meshes")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Control points, biharmonic coordinates and surface samples of a mesh, to an .npz file.
    Weights(weights_cmd::Args),
    /// Time and memory of the weights pipeline over meshes, resolutions and sizes.
    Bench(bench::Args),
    /// Meta-handles and their ranges for a mesh (with its weights), to an .npz file.
    Handles(handles_cmd::Args),
    /// Fit a source mesh to a target with the source's meta-handles: coefficients and deformed vertices.
    Fit(fit_cmd::Args),
    /// How well and how fast `fit` works: held-out pairs against simpler fits, a self-fit, a timing.
    BenchFit(bench_fit::Args),
    /// Time and memory of the networks: inference for one shape and one training step.
    BenchNets(bench_nets::Args),
    /// Time of one pull solve (the Blender Pull tool's per mouse move) on a rig of many vertices.
    BenchPull(bench_pull::Args),
    /// Time of the soft silhouette rasterizer (forward and backward) on meshes.
    BenchRender(bench_render::Args),
    /// A contact sheet PNG of shaded previews of meshes from several azimuths.
    Preview(preview_cmd::Args),
    /// Time of each training loss, forward and backward, at the authors' sizes.
    BenchLosses(bench_losses::Args),
    /// Import and preprocess training shapes (Sweet Home 3D furniture, procedural, a folder).
    Dataset(dataset_cmd::Args),
    /// Train the networks on preprocessed datasets (checkpoints; the same command resumes).
    Train(train_cmd::Args),
    /// Evaluate a model on held-out shapes: the paper's metrics, a markdown table, contact sheets.
    Eval(eval_cmd::Args),
    /// Show a model file's metadata; name its handles.
    Model(model_cmd::Args),
    /// A mesh's frame (up and front), the models' shape priors, and how well detection works.
    Orient(orient_cmd::Args),
}

fn main() -> ExitCode {
    // Rust ignores SIGPIPE, so printing into a closed pipe would panic; restore the default
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        // A write past the file size limit then fails with an error we report (and the old
        // output stays), instead of the signal killing the process mid-write.
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    #[cfg(unix)]
    remove_temporaries_on_signals();
    heap::keep_freed_memory();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Weights(args) => weights_cmd::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Handles(args) => handles_cmd::run(args),
        Command::Fit(args) => fit_cmd::run(args),
        Command::BenchFit(args) => bench_fit::run(args),
        Command::BenchNets(args) => bench_nets::run(args),
        Command::BenchPull(args) => bench_pull::run(args),
        Command::BenchRender(args) => bench_render::run(args),
        Command::Preview(args) => preview_cmd::run(args),
        Command::BenchLosses(args) => bench_losses::run(args),
        Command::Dataset(args) => dataset_cmd::run(args),
        Command::Train(args) => train_cmd::run(args),
        Command::Eval(args) => eval_cmd::run(args),
        Command::Model(args) => model_cmd::run(args),
        Command::Orient(args) => orient_cmd::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// On SIGINT or SIGTERM, the temporary files of the outputs being written are removed (the
/// outputs stay as they were) before the process ends with 128 + the signal, as shells expect.
/// The signals are blocked in every thread (threads started later inherit the mask) and taken
/// by one thread of their own, where removing files is safe (a signal handler could not lock).
#[cfg(unix)]
fn remove_temporaries_on_signals() {
    // SAFETY: plain libc calls on a signal set that lives on this stack for their duration.
    let set = unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        if libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) != 0 {
            return;
        }
        set
    };
    std::thread::spawn(move || {
        let mut signal = 0;
        // SAFETY: sigwait reads the set and writes the signal number.
        while unsafe { libc::sigwait(&set, &mut signal) } != 0 {}
        metahandles::files::remove_temporaries();
        std::process::exit(128 + signal);
    });
}

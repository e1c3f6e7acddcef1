//! The `musculoplan` command: the planner on the command line (same JSON as
//! the HTTP API, docs/model.md §17), the controller PC's motor bridge, and
//! the HTTP server. With no subcommand it serves HTTP (so `cargo run
//! --release` starts the server).
//!
//! Built without the `server` feature (the lean controller-PC binary), it
//! has no server, figures or OpenAPI document: `serve`, `openapi`, `plot`,
//! `healthcheck` and the bare command say so and exit 2.
//!
//! This file is the command line and its dispatch; [`cli::io`] reads
//! requests and prints answers, [`cli::runtime`] runs `serve` and `bridge`.

mod cli;

use std::path::PathBuf;
use std::process::ExitCode;
#[cfg(feature = "server")]
use std::time::Duration;

use clap::{Parser, Subcommand};
use cli::io::{answer, emit, fail, print_json, read_input};
use cli::runtime::bridge;
#[cfg(feature = "server")]
use cli::runtime::serve;
use musculoplan::bridge::controller::client::BridgeArgs;
use musculoplan::error::Error;
#[cfg(feature = "server")]
use musculoplan::plot::{self, PlotKind};
use musculoplan::{calibration, planner, scenarios};
use musculoplan_api::PlanRequest;
use musculoplan_api::batch::BatchResult;
use musculoplan_api::decode::decode_json;
#[cfg(feature = "server")]
use musculoplan_api::decode::decode_object;

#[derive(Parser)]
#[command(
    version,
    about = "Sensor-less trajectory shaping for musculoskeletal arms",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    /// Omitted: `serve`.
    #[command(subcommand)]
    command: Option<Command>,
    /// Flags of `serve`, accepted without the subcommand too.
    #[cfg(feature = "server")]
    #[command(flatten)]
    serve: musculoplan::http::ServeArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Plan one request (a file, or standard input) and print the response.
    Plan {
        /// Request JSON file; standard input if omitted.
        file: Option<PathBuf>,
    },
    /// Run the Monte Carlo robustness study of a request with a
    /// `robustness` object (a file, or standard input): the same JSON as
    /// `POST /v1/robustness`.
    Robustness {
        /// Request JSON file; standard input if omitted.
        file: Option<PathBuf>,
    },
    /// Fit the muscle arrangement to measured rest poses (a file, or
    /// standard input): the same JSON as `POST /v1/calibrate`.
    Calibrate {
        /// Request JSON file; standard input if omitted.
        file: Option<PathBuf>,
    },
    /// Choose the tensions whose rest poses determine the arrangement best
    /// (a file, or standard input): the same JSON as
    /// `POST /v1/calibrate/experiment`.
    CalibrateExperiment {
        /// Request JSON file; standard input if omitted.
        file: Option<PathBuf>,
    },
    /// Print the default arm (links, six muscles, elbow branch) as a request carries it.
    Defaults,
    /// Plan a JSON array of requests in parallel; prints an array of
    /// responses or error bodies, in order.
    Batch {
        /// Requests JSON file; standard input if omitted.
        file: Option<PathBuf>,
    },
    /// Plan a paper scenario (`fig4`, `table3`, `table3-a`.., `all`) five
    /// ways (conventional, shaped by SOCP, shaped by Nelder–Mead, tracking
    /// along the cubic and the quintic), simulate each for 10 s, and print
    /// the comparison table.
    Scenario {
        /// Which scenario(s).
        name: String,
        /// Print JSON (the five responses per scenario) instead of Markdown.
        #[arg(long)]
        json: bool,
    },
    /// Plan one request with every method (shaped, conventional, tracking) and
    /// print figure KIND (`path`, `timeseries`, `tension`, `potential`) as
    /// SVG; `robustness` runs the request's study (as `robustness` does)
    /// and draws it.
    #[cfg(feature = "server")]
    Plot {
        /// Which figure.
        kind: PlotKind,
        /// Request JSON file; standard input if omitted.
        file: Option<PathBuf>,
    },
    /// Print the paper's preset requests (`fig4`, `table3-a`..`table3-h`), or one of them.
    Scenarios {
        /// Preset name; all presets if omitted.
        name: Option<String>,
    },
    /// Controller-PC motor bridge: stream set-points from the server's
    /// `/v1/bridge` to a rig (UDP, serial, a ROS 2 topic, stdout or a
    /// simulated rig).
    Bridge(Box<BridgeArgs>),
    /// Serve the HTTP API (the default when no subcommand is given).
    #[cfg(feature = "server")]
    Serve(Box<musculoplan::http::ServeArgs>),
    /// Print the OpenAPI document as YAML (`musculoplan openapi > openapi.yaml`).
    #[cfg(feature = "server")]
    Openapi,
    /// Exit 0 if the server at `--listen` answers `GET /healthz` with 200
    /// (the container health check; the image has no curl).
    #[cfg(feature = "server")]
    Healthcheck {
        /// The server's listen address (unspecified IPs are probed on loopback).
        #[arg(long, env = "MUSCULOPLAN_LISTEN", default_value = "127.0.0.1:8080")]
        listen: std::net::SocketAddr,
    },
    /// The server's subcommands, in a build without them: each explains
    /// that and exits 2 instead of clap's "unrecognized subcommand".
    #[cfg(not(feature = "server"))]
    #[command(hide = true)]
    Serve(ServerOnly),
    #[cfg(not(feature = "server"))]
    #[command(hide = true)]
    Openapi(ServerOnly),
    #[cfg(not(feature = "server"))]
    #[command(hide = true)]
    Plot(ServerOnly),
    #[cfg(not(feature = "server"))]
    #[command(hide = true)]
    Healthcheck(ServerOnly),
}

/// Whatever arguments a server subcommand was given, in a build without it.
#[cfg(not(feature = "server"))]
#[derive(clap::Args)]
struct ServerOnly {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    _args: Vec<String>,
}

/// The answer of a server subcommand in the lean build: what is missing
/// and how to get it, exit 2 (a usage error, like clap's).
#[cfg(not(feature = "server"))]
fn server_only(what: &str) -> ExitCode {
    eprintln!(
        "musculoplan: {what} needs the `server` feature, which this build (the \
         controller-PC bridge build, --no-default-features) leaves out; it has \
         `bridge`, `plan`, `robustness`, `calibrate`, `calibrate-experiment`, \
         `defaults`, `scenarios`, `scenario` and `batch`. Build with default \
         features for the server."
    );
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let Some(command) = cli.command else {
        #[cfg(feature = "server")]
        return serve(cli.serve);
        #[cfg(not(feature = "server"))]
        return server_only("serving HTTP (the command without a subcommand)");
    };
    match command {
        Command::Plan { file } => answer(file.as_ref(), planner::plan),
        Command::Robustness { file } => answer(file.as_ref(), musculoplan::robustness::study),
        Command::Calibrate { file } => answer(file.as_ref(), calibration::calibrate),
        Command::CalibrateExperiment { file } => {
            answer(file.as_ref(), calibration::design_experiment)
        }
        #[cfg(feature = "server")]
        Command::Plot { kind, file } => {
            let bytes = match read_input(file.as_ref()) {
                Ok(b) => b,
                Err(e) => return fail(&e),
            };
            match decode_object::<PlanRequest>(&bytes)
                .map_err(Error::from_detail)
                .and_then(|r| plot::render(kind, &r))
            {
                Ok(figure) => {
                    if let Some(omitted) = &figure.omitted {
                        eprintln!("musculoplan: not drawn: {omitted} (the figure says why)");
                    }
                    emit(&figure.svg)
                }
                Err(e) => fail(&e),
            }
        }
        Command::Batch { file } => {
            let bytes = match read_input(file.as_ref()) {
                Ok(b) => b,
                Err(e) => return fail(&e),
            };
            let requests = match decode_json::<Vec<PlanRequest>>(&bytes) {
                Ok(r) => r,
                Err(e) => return fail(&Error::from_detail(e)),
            };
            // Typed to the end, so that `print_json` sees every number.
            let results: Vec<BatchResult> = planner::batch(&requests)
                .into_iter()
                .map(|r| match r {
                    Ok(resp) => BatchResult::Plan(Box::new(resp)),
                    Err(e) => BatchResult::Error(e.to_body()),
                })
                .collect();
            print_json(&results)
        }
        Command::Scenario { name, json } => match scenarios::compare(&name) {
            None => {
                eprintln!("musculoplan: no scenario `{name}`; try fig4, table3, table3-a.., all");
                ExitCode::FAILURE
            }
            Some(rows) if json => {
                let out: Vec<serde_json::Value> = rows
                    .iter()
                    .map(|c| {
                        let one = |r: &Result<musculoplan_api::PlanResponse, Error>| match r {
                            Ok(p) => serde_json::to_value(p).unwrap_or_default(),
                            Err(e) => serde_json::to_value(e.to_body()).unwrap_or_default(),
                        };
                        serde_json::json!({
                            "name": c.name,
                            "conventional": one(&c.conventional),
                            "socp": one(&c.socp),
                            "nelder_mead": one(&c.nelder_mead),
                            "tracking": one(&c.tracking),
                            "tracking_quintic": one(&c.tracking_quintic),
                        })
                    })
                    .collect();
                print_json(&out)
            }
            Some(rows) => emit(&scenarios::markdown(&rows)),
        },
        Command::Bridge(args) => bridge(*args),
        Command::Defaults => print_json(&planner::defaults()),
        Command::Scenarios { name: None } => {
            let all: serde_json::Map<String, serde_json::Value> = scenarios::all()
                .into_iter()
                .map(|(n, r)| (n, serde_json::to_value(r).unwrap_or_default()))
                .collect();
            print_json(&all)
        }
        Command::Scenarios { name: Some(name) } => match scenarios::get(&name) {
            Some(r) => print_json(&r),
            None => {
                eprintln!("musculoplan: no scenario `{name}`; try `musculoplan scenarios`");
                ExitCode::FAILURE
            }
        },
        #[cfg(feature = "server")]
        Command::Serve(args) => serve(*args),
        #[cfg(feature = "server")]
        Command::Openapi => emit(&musculoplan::http::openapi::yaml()),
        #[cfg(feature = "server")]
        Command::Healthcheck { listen } => {
            match musculoplan::http::health::probe(listen, Duration::from_secs(3)) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("musculoplan: unhealthy: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        #[cfg(not(feature = "server"))]
        Command::Serve(_) => server_only("`serve`"),
        #[cfg(not(feature = "server"))]
        Command::Openapi(_) => server_only("`openapi`"),
        #[cfg(not(feature = "server"))]
        Command::Plot(_) => server_only("`plot`"),
        #[cfg(not(feature = "server"))]
        Command::Healthcheck(_) => server_only("`healthcheck`"),
    }
}

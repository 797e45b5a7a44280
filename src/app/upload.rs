//! CLI glue for `riskroute upload` and `riskroute download` (SPEC §9). The whole session is
//! [`riskroute::link::session`]'s; this file turns the flags into its options and link settings,
//! builds the tokio runtime, draws the progress bars and prints.

use anyhow::Context;
use clap::{ArgGroup, Args};
use indicatif::ProgressBar;
use riskroute::fsio::{self, MissionFile};
use riskroute::link::driver::LinkConfig;
use riskroute::link::session::{
    self, Downloaded, PreparedUpload, Step, UploadError, UploadOptions,
};
use riskroute::link::transfer::RetryPolicy;
use riskroute::link::{load_signing_key, LinkError};
use riskroute::mission::Mission;
use std::path::{Path, PathBuf};

/// The exit codes `upload` can end with (the table is [`super::EXIT_CODES`]).
fn upload_exit_codes(code: u8) -> bool {
    matches!(code, 0..=2 | 4 | 10..=17)
}

/// The exit codes `download` can end with.
fn download_exit_codes(code: u8) -> bool {
    matches!(code, 0..=2 | 10..=12 | 14 | 15)
}

/// Connection flags shared by upload and download.
#[derive(Args, Debug, Clone)]
pub struct LinkArgs {
    /// MAVLink address: udpin:HOST:PORT (listen), udpout:HOST:PORT (send to), tcpout:HOST:PORT,
    /// tcpin:HOST:PORT.
    #[arg(long, value_name = "ADDR")]
    pub connect: String,
    /// Vehicle system id (default: the first autopilot HEARTBEAT).
    #[arg(long, value_name = "N")]
    pub target_system: Option<u8>,
    /// Vehicle component id (default: from that HEARTBEAT).
    #[arg(long, value_name = "N")]
    pub target_component: Option<u8>,
    /// MAVLink 2 signing key file: 64 hex characters (the 32-byte secret) or a passphrase,
    /// hashed with SHA-256 like MAVProxy's `signing setup`. Signs everything sent and accepts
    /// only correctly signed messages.
    #[arg(long, value_name = "FILE")]
    pub signing_key: Option<PathBuf>,
    /// Timeout for MISSION_COUNT / REQUEST_LIST / CLEAR_ALL, ms.
    #[arg(long, default_value_t = RetryPolicy::default().timeout_ms, value_name = "MS")]
    pub timeout_ms: u64,
    /// Timeout per mission item, ms.
    #[arg(long, default_value_t = RetryPolicy::default().item_timeout_ms, value_name = "MS")]
    pub item_timeout_ms: u64,
    /// Re-sends of one message before giving up (raise on very lossy links).
    #[arg(long, default_value_t = RetryPolicy::default().retries, value_name = "N")]
    pub retries: u32,
    /// How long to wait for the vehicle's HEARTBEAT, ms.
    #[arg(long, default_value_t = LinkConfig::new("").heartbeat_timeout_ms, value_name = "MS")]
    pub heartbeat_timeout_ms: u64,
    /// How long a MAV_MISSION_NO_SPACE answer to MISSION_COUNT is retried, ms (ArduCopter
    /// answers NO_SPACE for a moment after boot); 0 = refuse at once.
    #[arg(long, default_value_t = RetryPolicy::default().no_space_retry_ms, value_name = "MS")]
    pub no_space_retry_ms: u64,
}

/// Longest accepted timeout, ms (one hour).
const MAX_WAIT_MS: u64 = 3_600_000;
/// Most re-sends of one message.
const MAX_RETRIES: u32 = 1000;

impl LinkArgs {
    /// The defaults for `connect` (what the flags default to), e.g. for `plan --upload`.
    pub fn defaults(connect: &str) -> Self {
        let p = RetryPolicy::default();
        LinkArgs {
            connect: connect.to_string(),
            target_system: None,
            target_component: None,
            signing_key: None,
            timeout_ms: p.timeout_ms,
            item_timeout_ms: p.item_timeout_ms,
            retries: p.retries,
            heartbeat_timeout_ms: LinkConfig::new(connect).heartbeat_timeout_ms,
            no_space_retry_ms: p.no_space_retry_ms,
        }
    }

    fn config(&self) -> Result<LinkConfig, LinkError> {
        let mut c = LinkConfig::new(&self.connect);
        c.target_system = self.target_system;
        c.target_component = self.target_component;
        c.policy = RetryPolicy {
            timeout_ms: self.timeout_ms,
            item_timeout_ms: self.item_timeout_ms,
            retries: self.retries,
            no_space_retry_ms: self.no_space_retry_ms,
        };
        // Every wait is bounded by these: refuse values that would make "bounded" meaningless
        // (a u64::MAX timeout, billions of re-sends) before anything is sent.
        for (flag, v, min) in [
            ("--timeout-ms", self.timeout_ms, 1),
            ("--item-timeout-ms", self.item_timeout_ms, 1),
            ("--heartbeat-timeout-ms", self.heartbeat_timeout_ms, 0),
            ("--no-space-retry-ms", self.no_space_retry_ms, 0),
        ] {
            if !(min..=MAX_WAIT_MS).contains(&v) {
                return Err(LinkError::BadInput(format!(
                    "{flag} {v} is out of range: must be {min}..={MAX_WAIT_MS} ms (one hour)"
                )));
            }
        }
        if self.retries > MAX_RETRIES {
            return Err(LinkError::BadInput(format!(
                "--retries {} is out of range: must be 0..={MAX_RETRIES}",
                self.retries
            )));
        }
        c.heartbeat_timeout_ms = self.heartbeat_timeout_ms;
        if let Some(p) = &self.signing_key {
            c.signing_key = Some(load_signing_key(p)?);
        }
        Ok(c)
    }
}

/// `riskroute upload`: send a mission (and optionally fence/rally) and verify it by read-back.
#[derive(Args, Debug, Clone)]
#[command(after_help = super::exit_codes_help(upload_exit_codes))]
#[command(group(ArgGroup::new("source").required(true).args(["plan", "mission_json"])))]
pub struct UploadArgs {
    /// Connection.
    #[command(flatten)]
    pub link: LinkArgs,
    /// QGroundControl .plan file to upload.
    #[arg(long, value_name = "FILE")]
    pub plan: Option<PathBuf>,
    /// A riskroute Mission as JSON (serde), for tests.
    #[arg(long, value_name = "FILE", hide = true)]
    pub mission_json: Option<PathBuf>,
    /// Also upload the geofence (inclusion boundary + no-fly exclusions), MISSION_TYPE_FENCE.
    #[arg(long)]
    pub fence: bool,
    /// Also upload the rally points, MISSION_TYPE_RALLY.
    #[arg(long)]
    pub rally: bool,
    /// Send MISSION_CLEAR_ALL for each uploaded type first.
    #[arg(long)]
    pub clear: bool,
    /// Skip the read-back verification.
    #[arg(long)]
    pub no_verify: bool,
    /// Test aid: after the verified upload, read each list back again and require every field
    /// to be exactly what riskroute's storage model says the autopilot returns (kept or not).
    /// For checking a fake vehicle against the model; a real vehicle's defaults may differ.
    #[arg(long, hide = true)]
    pub strict_readback: bool,
}

impl UploadArgs {
    /// What `plan --upload ADDR` does: the mission and its geofence, link defaults, verified.
    pub fn plan_upload(connect: &str) -> Self {
        UploadArgs {
            link: LinkArgs::defaults(connect),
            plan: None,
            mission_json: None,
            fence: true,
            rally: false,
            clear: false,
            no_verify: false,
            strict_readback: false,
        }
    }
}

/// `riskroute download`: read mission, fence and rally from the vehicle.
#[derive(Args, Debug, Clone)]
#[command(after_help = super::exit_codes_help(download_exit_codes))]
pub struct DownloadArgs {
    /// Connection.
    #[command(flatten)]
    pub link: LinkArgs,
    /// Output file: FILE.plan (QGroundControl plan) or FILE.json (a riskroute Mission).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

fn read_mission(args: &UploadArgs) -> Result<Mission, LinkError> {
    let (path, kind) = match &args.mission_json {
        Some(p) => (p.as_path(), MissionFile::Json),
        None => (
            args.plan.as_deref().unwrap_or(Path::new("-")),
            MissionFile::Plan,
        ),
    };
    fsio::read_mission(path, kind).map_err(|e| LinkError::BadInput(riskroute::error_chain(&e)))
}

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("starting the tokio runtime")
}

/// Runs `riskroute upload`.
pub fn run_upload(args: UploadArgs) -> anyhow::Result<()> {
    let mission = read_mission(&args)?;
    send(&mission, &args)
}

/// Check `mission` with the safety checker, then upload it as `args` say (the `.plan` source
/// fields of `args` are ignored). Used by `upload` and by `plan --upload`.
pub fn send(mission: &Mission, args: &UploadArgs) -> anyhow::Result<()> {
    let opts = UploadOptions {
        fence: args.fence,
        rally: args.rally,
        clear: args.clear,
        verify: !args.no_verify,
        strict_readback: args.strict_readback,
    };
    let upload = PreparedUpload::prepare(mission, opts).map_err(|e| match e {
        UploadError::Refused(_) => super::classify(e, super::ExitClass::Safety),
        UploadError::Link(e) => e.into(),
    })?;
    let cfg = args.link.config()?;
    let mut bar = Bar::default();
    let uploaded = runtime()?.block_on(upload.send(&cfg, &mut |step| bar.show(step)))?;
    println!("{uploaded}");
    Ok(())
}

/// Runs `riskroute download`.
pub fn run_download(args: DownloadArgs) -> anyhow::Result<()> {
    let cfg = args.link.config()?;
    let is_plan = args.out.extension().is_some_and(|e| e == "plan");
    let mut bar = Bar::default();
    let Downloaded {
        mission,
        vehicle: v,
        counts,
    } = runtime()?.block_on(session::download(&cfg, &mut |step| bar.show(step)))?;
    let text = if is_plan {
        riskroute::export::plan_file::to_plan_json(&mission)
    } else {
        riskroute::export::mission_json::to_json(&mission)?
    };
    // An output file that cannot be written is a bad --out (exit 2), as for `plan`.
    fsio::write_file(&args.out, text.as_bytes())
        .map_err(|e| super::classify(e, super::ExitClass::BadInput))?;
    println!(
        "downloaded mission ({} items), fence ({} items), rally ({} items) from system {} \
         component {} ({}) to {}",
        counts[0],
        counts[1],
        counts[2],
        v.system,
        v.component,
        v.autopilot,
        args.out.display()
    );
    Ok(())
}

/// The progress bar of the list being moved, on stderr when it is a terminal, and the notes.
#[derive(Default)]
struct Bar {
    bar: Option<ProgressBar>,
}

impl Bar {
    fn show(&mut self, step: Step<'_>) {
        match step {
            Step::StorageNote { autopilot, note } => eprintln!("warning: {autopilot}: {note}"),
            Step::Begin { ty, items } => {
                let pb =
                    super::progress_bar(items as u64, "{prefix:>8} [{bar:30}] {pos}/{len} items");
                pb.set_prefix(ty.to_string());
                self.bar = Some(pb);
            }
            Step::Progress { done, total } => {
                if let Some(b) = &self.bar {
                    b.set_length(total as u64);
                    b.set_position(done as u64);
                }
            }
            Step::End => {
                if let Some(b) = self.bar.take() {
                    b.finish_and_clear();
                }
            }
            Step::Uploaded(report) => println!("{report}"),
            Step::Empty { ty, refusal } => {
                eprintln!("note: {refusal}; treating the {ty} list as empty")
            }
        }
    }
}

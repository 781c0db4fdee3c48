//! `wildtwin export-rrd RECORDING [--out FILE.rrd]`: a recording rewritten
//! as Rerun's native `.rrd` with a blueprint ([`wildtwin::record::rrd`],
//! cargo feature `rerun`).

use anyhow::Result;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
#[command(after_help = "Examples (a build with the `rerun` feature):
  wildtwin export-rrd recordings/cp-test-car-loaded-on-cp-mountain-sub.mcap
  wildtwin export-rrd recordings/cp-test-car-loaded-on-cp-mountain-sub.mcap --out pass.rrd")]
pub struct ExportArgs {
    /// The MCAP recording.
    recording: PathBuf,
    /// The .rrd to write [default: the recording's name with .rrd].
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(args: &ExportArgs) -> Result<()> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.recording.with_extension("rrd"));
    check_available(&out)?;
    export_file(&args.recording, &out)?;
    say!("wrote {}: open it with `rerun {}`", out.display(), out.display());
    Ok(())
}

/// Export `recording` to `out`, read in one streaming pass and written as
/// `out.partial`, renamed when complete.
#[cfg(feature = "rerun")]
pub fn export_file(recording: &Path, out: &Path) -> Result<()> {
    let name = recording.display().to_string();
    let (_, source) =
        detector::reader::open(recording, &name).map_err(|e| super::input_error(e.to_string()))?;
    let output = wildtwin::record::Output::check(out).map_err(|e| super::input_error(e.to_string()))?;
    match wildtwin::record::rrd::export(source, &name, output.partial()) {
        Ok(_) => output.commit().map_err(|e| super::input_error(e.to_string())),
        Err(e) => {
            output.abandon();
            Err(match e {
                wildtwin::record::rrd::ExportError::Mcap { .. } => super::input_error(e.to_string()),
                e => e.into(),
            })
        }
    }
}

/// Without the `rerun` feature there is no exporter.
#[cfg(not(feature = "rerun"))]
pub fn export_file(_recording: &Path, out: &Path) -> Result<()> {
    check_available(out)
}

/// Refuse an export this build cannot make, before any work is done.
pub fn check_available(out: &Path) -> Result<()> {
    if cfg!(feature = "rerun") {
        return Ok(());
    }
    Err(super::input_error(format!(
        "{}: this wildtwin was built without the `rerun` feature; build it with \
         `cargo build --release --features rerun` (or open the .mcap in Rerun directly: `rerun FILE.mcap`)",
        out.display()
    )))
}

//! `biomcap report FILE.derived.mcap -o report.html`

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;

#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// The processed MCAP file (`biomcap process` output).
    pub file: PathBuf,
    /// Output HTML file.
    #[arg(short, long)]
    pub output: PathBuf,
}

pub fn run(args: &ReportArgs) -> anyhow::Result<ExitCode> {
    let bytes = std::fs::read(&args.file).with_context(|| format!("{}: cannot read", args.file.display()))?;
    let title = args.file.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let html = biomcap::report::report_bytes(&title, &bytes).with_context(|| args.file.display().to_string())?;
    let path = &args.output;
    biomcap::mcap_io::writer::write_bytes_atomically(path, html.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))?;
    eprintln!("wrote {} ({} bytes)", path.display(), html.len());
    Ok(ExitCode::SUCCESS)
}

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
    /// Replace the output if it exists; an input is never replaced.
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: &ReportArgs) -> anyhow::Result<ExitCode> {
    super::out::check(&args.output, &[args.file.as_path()], args.force)?;
    let bytes = std::fs::read(&args.file).with_context(|| format!("{}: cannot read", args.file.display()))?;
    biomcap::mcap_io::kind::require_mcap(&args.file, &bytes)?;
    let title = args.file.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let html = biomcap::report::report_bytes(&title, &bytes).with_context(|| args.file.display().to_string())?;
    let path = &args.output;
    super::out::write_file(path, html.as_bytes(), &[args.file.as_path()], args.force)?;
    eprintln!("wrote {} ({} bytes)", path.display(), html.len());
    Ok(ExitCode::SUCCESS)
}

//! `biomcap export FILE.mcap --topic TOPIC [-o FILE.csv]`

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;

use biomcap::mcap_io::export::export_topic;

#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The MCAP file to read.
    pub file: PathBuf,
    /// Topic to export, e.g. /markers or /forceplate/1.
    #[arg(long)]
    pub topic: String,
    /// Output CSV file (default: standard output).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

pub fn run(args: &ExportArgs) -> anyhow::Result<ExitCode> {
    let bytes = std::fs::read(&args.file).with_context(|| format!("{}: cannot read", args.file.display()))?;
    let ctx = || format!("{}", args.file.display());
    match &args.output {
        None => {
            let stdout = std::io::stdout();
            let mut lock = stdout.lock();
            export_topic(&bytes, &args.topic, &mut lock).with_context(ctx)?;
            lock.flush().ok();
        }
        Some(path) => {
            let mut tmp = biomcap::mcap_io::writer::temp_beside(path)
                .with_context(|| format!("{}: cannot create", path.display()))?;
            let s = export_topic(&bytes, &args.topic, &mut tmp).with_context(ctx)?;
            tmp.flush()?;
            biomcap::mcap_io::writer::persist(tmp, path)
                .with_context(|| format!("{}: cannot write", path.display()))?;
            eprintln!("wrote {} ({} rows, {} columns)", path.display(), s.rows, s.columns);
        }
    }
    Ok(ExitCode::SUCCESS)
}

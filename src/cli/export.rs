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
    /// Replace the output if it exists; an input is never replaced.
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: &ExportArgs) -> anyhow::Result<ExitCode> {
    let bytes = std::fs::read(&args.file).with_context(|| format!("{}: cannot read", args.file.display()))?;
    if let Some(path) = &args.output {
        super::out::check(path, &[args.file.as_path()], args.force)?;
    }
    biomcap::mcap_io::kind::require_mcap(&args.file, &bytes)?;
    let ctx = || format!("{}", args.file.display());
    match &args.output {
        None => {
            let mut out = std::io::BufWriter::new(super::out::Stdout::default());
            let result = export_topic(&bytes, &args.topic, &mut out).map(|_| ()).and_then(|()| {
                out.flush().map_err(|e| biomcap::mcap_io::McapIoError::Io { path: "<stdout>".into(), source: e })
            });
            // A closed pipe (`| head`) ends the export quietly.
            if out.get_ref().broken {
                return Ok(ExitCode::SUCCESS);
            }
            result.with_context(ctx)?;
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

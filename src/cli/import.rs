//! `biomcap import INPUT -o OUT.mcap`

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;

use biomcap::import::{ImportOptions, import_path};
use biomcap::mcap_io::{Attachment, media_type, write_session};
use biomcap::units::Newtons;

#[derive(Debug, clap::Args)]
pub struct ImportArgs {
    /// The export to convert (.c3d).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output MCAP file.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Store the source file(s) inside the MCAP as attachments.
    #[arg(long)]
    pub attach_source: bool,
    /// Vertical force (N) below which the centre of pressure is marked invalid.
    #[arg(long, default_value_t = 20.0)]
    pub cop_threshold: f64,
}

pub fn run(args: &ImportArgs) -> anyhow::Result<ExitCode> {
    if !(args.cop_threshold.is_finite() && args.cop_threshold >= 0.0) {
        anyhow::bail!("--cop-threshold must be a non-negative number of newtons, got {}", args.cop_threshold);
    }
    let opts = ImportOptions { cop_threshold: Newtons(args.cop_threshold) };
    let session = match args.inputs.as_slice() {
        [one] => import_path(one, &opts)?,
        _ => anyhow::bail!("importing several inputs into one session is not supported yet"),
    };
    for w in &session.meta.warnings {
        eprintln!("warning: {w}");
    }
    let mut attachments = Vec::new();
    if args.attach_source {
        for (input, src) in args.inputs.iter().zip(&session.meta.sources) {
            let data = std::fs::read(input).with_context(|| format!("{}: cannot read", input.display()))?;
            attachments.push(Attachment {
                name: src.name.clone(),
                media_type: media_type(&src.format).to_string(),
                data,
            });
        }
    }
    let summary = write_session(&session, &args.output, attachments)?;
    eprintln!(
        "wrote {} ({} messages on {} channels, {} bytes)",
        args.output.display(),
        summary.messages,
        summary.channels,
        summary.bytes
    );
    Ok(ExitCode::SUCCESS)
}

//! EVENT group and header events (FORMATS.md §1.2, §1.6), shifted onto the session time base.
//! Event times count from frame 1 of the original capture, the session from the first stored
//! frame: `t_session = t − (first_frame − 1) / POINT:RATE`.

use super::header::Header;
use super::parameters::Parameters;
use crate::session::Event;
use crate::units::Seconds;

/// Events of the EVENT group then the header, shifted by `shift` seconds (subtracted).
pub fn events(params: &Parameters, header: &Header, shift: f64, warnings: &mut Vec<String>) -> Vec<Event> {
    let mut out = Vec::new();
    if let Some(times) = params.get("EVENT", "TIMES") {
        let t = times.f64s();
        let n_times = t.len() / 2;
        let used = params.get("EVENT", "USED").and_then(|p| p.first_u16()).map_or(n_times, usize::from);
        if used > n_times {
            warnings.push(format!("EVENT:USED = {used} but EVENT:TIMES holds {n_times} events; reading {n_times}"));
        }
        let n = used.min(n_times);
        let col = |name: &str| params.get("EVENT", name).map(|p| p.strings()).unwrap_or_default();
        let (contexts, labels, descriptions, subjects) =
            (col("CONTEXTS"), col("LABELS"), col("DESCRIPTIONS"), col("SUBJECTS"));
        let at = |v: &Vec<String>, i: usize| v.get(i).cloned().unwrap_or_default();
        for i in 0..n {
            let (label, context) = (at(&labels, i), at(&contexts, i));
            let time = 60.0 * t[2 * i] + t[2 * i + 1];
            if label.is_empty() && context.is_empty() {
                continue; // an unused slot
            }
            if !time.is_finite() {
                warnings.push(format!("EVENT {i} ({context} {label}) has a non-finite time; skipped"));
                continue;
            }
            out.push(Event {
                time: Seconds(time - shift),
                context,
                label,
                description: at(&descriptions, i),
                subject: at(&subjects, i),
            });
        }
    }
    for e in &header.events {
        let t = f64::from(e.time);
        if !t.is_finite() || (e.label.is_empty() && t == 0.0) {
            continue;
        }
        out.push(Event {
            time: Seconds(t - shift),
            context: String::new(),
            label: e.label.clone(),
            description: "C3D header event".into(),
            subject: String::new(),
        });
    }
    out
}

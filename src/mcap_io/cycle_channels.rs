//! `/gait/cycles`: one `GaitCycle` per stride of stage `gait_cycles` ([`crate::gait::cycles`]),
//! logged at its opening touch-down, in time order.

use std::borrow::Cow;
use std::collections::BTreeMap;

use prost::Message as _;

use super::writer::ChannelSource;
use crate::dynamics::Side;
use crate::gait::cycles::{CYCLE_POINTS, GaitCycles};
use crate::proto::v1 as pb;
use crate::units::Seconds;

pub use crate::topics::GAIT_CYCLES as CYCLES_TOPIC;

/// `/gait/cycles` of one trial.
pub struct CycleChannel<'a> {
    pub cycles: &'a GaitCycles,
}

impl ChannelSource for CycleChannel<'_> {
    fn topic(&self) -> Cow<'_, str> {
        Cow::Borrowed(CYCLES_TOPIC)
    }
    fn schema_name(&self) -> &str {
        "biomcap.v1.GaitCycle"
    }
    fn metadata(&self) -> BTreeMap<String, String> {
        let c = self.cycles;
        let mut m = BTreeMap::new();
        m.insert("event_source".to_string(), c.source.name().to_string());
        m.insert("in_place".to_string(), c.in_place.to_string());
        m.insert("points_per_cycle".to_string(), CYCLE_POINTS.to_string());
        m.insert(
            "ground_velocity_m_s".to_string(),
            format!("{} {} {}", c.ground_velocity.x, c.ground_velocity.y, c.ground_velocity.z),
        );
        m
    }
    fn len(&self) -> usize {
        self.cycles.strides.len()
    }
    fn time(&self, i: usize) -> Seconds {
        Seconds(self.cycles.strides.get(i).map_or(0.0, |s| s.start_s.max(0.0)))
    }
    fn encode(&self, i: usize, buf: &mut Vec<u8>) {
        let Some(s) = self.cycles.strides.get(i) else { return };
        let p = &s.params;
        pb::GaitCycle {
            side: if s.side == Side::Left { "left" } else { "right" }.into(),
            start_s: s.start_s,
            end_s: s.end_s,
            toe_off_s: s.toe_off_s,
            event_source: self.cycles.source.name().into(),
            in_place: self.cycles.in_place,
            speed_m_s: p.speed_m_s,
            cadence_steps_min: p.cadence_steps_min,
            stride_length_m: p.stride_length_m,
            step_length_m: p.step_length_m,
            stride_time_s: p.stride_time_s,
            step_time_s: p.step_time_s,
            stance_pct: p.stance_pct,
            double_support_pct: p.double_support_pct,
            curves: s
                .curves
                .iter()
                .map(|c| pb::CycleCurve { name: c.name.clone(), unit: c.unit.clone(), values: c.values.clone() })
                .collect(),
            start_source: s.origins[0].label(),
            toe_off_source: s.origins[1].label(),
            end_source: s.origins[2].label(),
        }
        .encode(buf)
        .ok();
    }
}

//! Gait analysis from kinematics: contact events and phases ([`events`]), gait cycles and
//! spatio-temporal parameters ([`cycles`]), a foot's contact at a record's ends ([`end_contact`]), events from the force plates for the
//! cycles ([`plate_events`]), and the split of the
//! net hip load between the legs in double support ([`split`], METHODS.md §3).

pub mod cycles;
pub mod end_contact;
pub mod estimate;
pub mod events;
pub mod foot_cop;
pub mod plate_events;
pub mod split;

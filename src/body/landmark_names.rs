//! Landmark names as labs write them: the name-normalisation layer of marker-model matching.
//!
//! Labs name one anatomical landmark in many ways: `R_IAS`, `RASIS`, `RASI`, `r.asis`,
//! `ASIS_R`, `Right ASIS`, `LeftASIS`. [`parse`] reduces a marker name to a side and a
//! [`Landmark`]: any case; the side as a prefix or suffix (`L`, `R`, `Left`, `Right`, `Lt`,
//! `Rt`), with a separator (`_`, space, `.`, `-`) or none; and the common aliases of each
//! landmark (ISB / Van Sint Jan, Plug-in Gait, Helen Hayes, CAST and OpenSim example names).
//! [`match_names`] then finds, for the markers a model names, the file's markers that denote
//! the same landmark on the same side, so a model written with one naming fits files that use
//! another.

use std::collections::{BTreeMap, BTreeSet};

use crate::body::joint_centres::Side;

/// An anatomical landmark (or a conventional marker place) that labs name differently.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Landmark {
    /// Anterior superior iliac spine (ISB `IAS`).
    Asis,
    /// Posterior superior iliac spine (ISB `IPS`).
    Psis,
    /// A single sacral marker (between the PSIS).
    Sacrum,
    /// Greater trochanter (ISB `FTC`).
    Trochanter,
    /// Lateral femoral epicondyle (ISB `FLE`; PiG `KNE`).
    LateralEpicondyle,
    /// Medial femoral epicondyle (ISB `FME`).
    MedialEpicondyle,
    /// Apex of the fibula head (ISB `FAX`).
    FibulaHead,
    /// Tibial tuberosity (ISB `TTC`).
    TibialTuberosity,
    /// Lateral malleolus (ISB `FAL`; PiG `ANK`).
    LateralMalleolus,
    /// Medial malleolus (ISB `TAM`).
    MedialMalleolus,
    /// Calcaneus, heel (ISB `FCC`; PiG `HEE`).
    Heel,
    /// First metatarsal head (ISB `FM1`).
    Metatarsal1,
    /// Second metatarsal head (ISB `FM2`; PiG `TOE`).
    Metatarsal2,
    /// Fifth metatarsal head (ISB `FM5`).
    Metatarsal5,
    /// 7th cervical vertebra (ISB `CV7`).
    C7,
    /// 10th thoracic vertebra (ISB `TV10`).
    T10,
    /// 8th thoracic vertebra (ISB `TV8`, Wu 2005's thorax).
    T8,
    /// Xiphoid process (ISB `SXS`; PiG `STRN`).
    Xiphoid,
    /// Jugular notch (ISB `SJN`; PiG `CLAV`).
    JugularNotch,
    /// Acromion (ISB `SAE`; PiG `SHO`).
    Acromion,
    /// Lateral humeral epicondyle (ISB `HLE`; PiG `ELB`).
    LateralElbow,
    /// Medial humeral epicondyle (ISB `HME`).
    MedialElbow,
    /// Radial styloid (ISB `RSP`; PiG `WRA`).
    RadialStyloid,
    /// Ulnar styloid / head (ISB `UHE`; PiG `WRB`).
    UlnarStyloid,
    /// Thigh wand or lateral thigh marker (Helen Hayes, PiG `THI`): no landmark, a marker place.
    ThighWand,
    /// Tibia wand or lateral shank marker (Helen Hayes, PiG `TIB`).
    ShankWand,
}

/// Whether a landmark exists on both sides (a side is then required in the name).
fn bilateral(l: Landmark) -> bool {
    !matches!(
        l,
        Landmark::Sacrum | Landmark::C7 | Landmark::T10 | Landmark::T8 | Landmark::Xiphoid | Landmark::JugularNotch
    )
}

/// Aliases, lower case, without side and separators.
const ALIASES: &[(&str, Landmark)] = &[
    ("asis", Landmark::Asis),
    ("ias", Landmark::Asis),
    ("asi", Landmark::Asis),
    ("psis", Landmark::Psis),
    ("ips", Landmark::Psis),
    ("psi", Landmark::Psis),
    ("sacr", Landmark::Sacrum),
    ("sacrum", Landmark::Sacrum),
    ("s2", Landmark::Sacrum),
    ("sacral", Landmark::Sacrum),
    ("vsacral", Landmark::Sacrum),
    ("ftc", Landmark::Trochanter),
    ("gt", Landmark::Trochanter),
    ("gtr", Landmark::Trochanter),
    ("troch", Landmark::Trochanter),
    ("trochanter", Landmark::Trochanter),
    ("fle", Landmark::LateralEpicondyle),
    ("lfe", Landmark::LateralEpicondyle),
    ("kne", Landmark::LateralEpicondyle),
    ("knee", Landmark::LateralEpicondyle),
    ("lkne", Landmark::LateralEpicondyle),
    ("lknee", Landmark::LateralEpicondyle),
    ("kneelat", Landmark::LateralEpicondyle),
    ("latknee", Landmark::LateralEpicondyle),
    ("lfc", Landmark::LateralEpicondyle),
    ("latepicondyle", Landmark::LateralEpicondyle),
    ("lateralepicondyle", Landmark::LateralEpicondyle),
    ("fme", Landmark::MedialEpicondyle),
    ("mfe", Landmark::MedialEpicondyle),
    ("knm", Landmark::MedialEpicondyle),
    ("mkne", Landmark::MedialEpicondyle),
    ("mknee", Landmark::MedialEpicondyle),
    ("kneemed", Landmark::MedialEpicondyle),
    ("medknee", Landmark::MedialEpicondyle),
    ("mfc", Landmark::MedialEpicondyle),
    ("medepicondyle", Landmark::MedialEpicondyle),
    ("medialepicondyle", Landmark::MedialEpicondyle),
    ("fax", Landmark::FibulaHead),
    ("fh", Landmark::FibulaHead),
    ("ttc", Landmark::TibialTuberosity),
    ("tt", Landmark::TibialTuberosity),
    ("fal", Landmark::LateralMalleolus),
    ("lmal", Landmark::LateralMalleolus),
    ("ank", Landmark::LateralMalleolus),
    ("ankle", Landmark::LateralMalleolus),
    ("lank", Landmark::LateralMalleolus),
    ("anklelat", Landmark::LateralMalleolus),
    ("latankle", Landmark::LateralMalleolus),
    ("lm", Landmark::LateralMalleolus),
    ("latmalleolus", Landmark::LateralMalleolus),
    ("lateralmalleolus", Landmark::LateralMalleolus),
    ("tam", Landmark::MedialMalleolus),
    ("mmal", Landmark::MedialMalleolus),
    ("mank", Landmark::MedialMalleolus),
    ("mankle", Landmark::MedialMalleolus),
    ("ankm", Landmark::MedialMalleolus),
    ("anklemed", Landmark::MedialMalleolus),
    ("medankle", Landmark::MedialMalleolus),
    ("mm", Landmark::MedialMalleolus),
    ("medmalleolus", Landmark::MedialMalleolus),
    ("medialmalleolus", Landmark::MedialMalleolus),
    ("hee", Landmark::Heel),
    ("heel", Landmark::Heel),
    ("fcc", Landmark::Heel),
    ("cal", Landmark::Heel),
    ("calc", Landmark::Heel),
    ("mt1", Landmark::Metatarsal1),
    ("fm1", Landmark::Metatarsal1),
    ("met1", Landmark::Metatarsal1),
    ("mth1", Landmark::Metatarsal1),
    ("mt2", Landmark::Metatarsal2),
    ("fm2", Landmark::Metatarsal2),
    ("met2", Landmark::Metatarsal2),
    ("toe", Landmark::Metatarsal2),
    ("mt5", Landmark::Metatarsal5),
    ("fm5", Landmark::Metatarsal5),
    ("met5", Landmark::Metatarsal5),
    ("mth5", Landmark::Metatarsal5),
    ("c7", Landmark::C7),
    ("cv7", Landmark::C7),
    ("t10", Landmark::T10),
    ("tv10", Landmark::T10),
    ("t8", Landmark::T8),
    ("tv8", Landmark::T8),
    ("sxs", Landmark::Xiphoid),
    ("strn", Landmark::Xiphoid),
    ("px", Landmark::Xiphoid),
    ("xiphoid", Landmark::Xiphoid),
    ("sjn", Landmark::JugularNotch),
    ("snj", Landmark::JugularNotch),
    ("clav", Landmark::JugularNotch),
    ("ij", Landmark::JugularNotch),
    ("jugular", Landmark::JugularNotch),
    ("sae", Landmark::Acromion),
    ("saj", Landmark::Acromion),
    ("sho", Landmark::Acromion),
    ("acr", Landmark::Acromion),
    ("acromion", Landmark::Acromion),
    ("shoulder", Landmark::Acromion),
    ("hle", Landmark::LateralElbow),
    ("elb", Landmark::LateralElbow),
    ("elbow", Landmark::LateralElbow),
    ("lel", Landmark::LateralElbow),
    ("hme", Landmark::MedialElbow),
    ("mel", Landmark::MedialElbow),
    ("melb", Landmark::MedialElbow),
    ("melbow", Landmark::MedialElbow),
    ("rsp", Landmark::RadialStyloid),
    ("rs", Landmark::RadialStyloid),
    ("wra", Landmark::RadialStyloid),
    ("uhe", Landmark::UlnarStyloid),
    ("usp", Landmark::UlnarStyloid),
    ("us", Landmark::UlnarStyloid),
    ("wrb", Landmark::UlnarStyloid),
    ("thi", Landmark::ThighWand),
    ("thigh", Landmark::ThighWand),
    ("thw", Landmark::ThighWand),
    ("thighwand", Landmark::ThighWand),
    ("tib", Landmark::ShankWand),
    ("tibia", Landmark::ShankWand),
    ("tbw", Landmark::ShankWand),
    ("tibiawand", Landmark::ShankWand),
    ("shank", Landmark::ShankWand),
    ("sha", Landmark::ShankWand),
    ("shankwand", Landmark::ShankWand),
];

fn alias(stem: &str) -> Option<Landmark> {
    ALIASES.iter().find(|(a, _)| *a == stem).map(|(_, l)| *l)
}

/// Side words, longest first so `left` is tried before `l`.
const SIDES: [(&str, Side); 6] = [
    ("left", Side::Left),
    ("right", Side::Right),
    ("lt", Side::Left),
    ("rt", Side::Right),
    ("l", Side::Left),
    ("r", Side::Right),
];

fn is_separator(c: char) -> bool {
    matches!(c, '_' | ' ' | '.' | '-' | ':')
}

/// The side and landmark a marker name denotes, or None when it is no known landmark (or a
/// bilateral landmark named without a side). `Subject:` prefixes (Nexus) are dropped.
pub fn parse(name: &str) -> Option<(Option<Side>, Landmark)> {
    parse_ranked(name).map(|(side, l, _)| (side, l))
}

/// [`parse`] with how the side was read: 0 a separate token (`R_IAS`, `ASIS right`) or no side
/// (midline), 1 glued before the stem (`RASI`, `RightASIS`), 2 glued after it (`ASISR`). Where
/// two markers of a file read as one landmark, the surer reading wins: `LKNE` (1) over
/// Plug-in Gait's femur axis point `LFEL` (2, `LFE` + `L`).
fn parse_ranked(name: &str) -> Option<(Option<Side>, Landmark, u8)> {
    let name = name.rsplit(':').next().unwrap_or(name).trim().to_ascii_lowercase();
    // Tokens split at separators; the side may be a whole token, or glued to the stem.
    let tokens: Vec<&str> = name.split(is_separator).filter(|t| !t.is_empty()).collect();
    let joined: String = tokens.concat();
    let mut candidates: Vec<(Option<Side>, String, u8)> = vec![(None, joined.clone(), 0)];
    if tokens.len() > 1 {
        for (word, side) in SIDES {
            if tokens[0] == word {
                candidates.push((Some(side), tokens[1..].concat(), 0));
            }
            if tokens[tokens.len() - 1] == word {
                candidates.push((Some(side), tokens[..tokens.len() - 1].concat(), 0));
            }
        }
    }
    for (word, side) in SIDES {
        if let Some(rest) = joined.strip_prefix(word) {
            candidates.push((Some(side), rest.to_string(), 1));
        }
        if let Some(rest) = joined.strip_suffix(word) {
            candidates.push((Some(side), rest.to_string(), 2));
        }
    }
    // A separated side word beats a glued one; a side-less reading only for midline landmarks.
    candidates.into_iter().find_map(|(side, stem, rank)| {
        let l = alias(&stem)?;
        match (side, bilateral(l)) {
            (Some(_), true) | (None, false) => Some((side, l, rank)),
            _ => None,
        }
    })
}

/// A marker name compared loosely, for names that are no known landmark (`R_SIA`, `L_HM2`,
/// `RFHD`): lower case, without `Subject:` prefix and separators, with a side *word* (`L`, `R`,
/// `Left`, `Right`, `Lt`, `Rt`) split off when it stands apart as the first or last token, or a
/// spelt-out `left`/`right` glued at either end. A lone glued letter is not split (`RFHD` stays
/// `rfhd`): for unknown names it cannot be told from the stem's own first letter.
fn loose_key(name: &str) -> (Option<Side>, String) {
    let name = name.rsplit(':').next().unwrap_or(name).trim().to_ascii_lowercase();
    let tokens: Vec<&str> = name.split(is_separator).filter(|t| !t.is_empty()).collect();
    if tokens.len() > 1 {
        for (word, side) in SIDES {
            if tokens[0] == word {
                return (Some(side), tokens[1..].concat());
            }
            if tokens[tokens.len() - 1] == word {
                return (Some(side), tokens[..tokens.len() - 1].concat());
            }
        }
    }
    let joined = tokens.concat();
    for (word, side) in [("left", Side::Left), ("right", Side::Right)] {
        if let Some(rest) = joined.strip_prefix(word).or_else(|| joined.strip_suffix(word))
            && !rest.is_empty()
        {
            return (Some(side), rest.to_string());
        }
    }
    (None, joined)
}

/// For each name in `wanted` that `available` lacks exactly, the one name of `available` that
/// denotes the same landmark on the same side (names matching several markers are left out);
/// for a name that is no known landmark, the one name equal to it but for case, separators and
/// how the side is written ([`loose_key`]: `R_SIA` ↔ `r_sia`, `SIA.R`, `Right SIA`).
pub fn match_names<'a>(wanted: &BTreeSet<&str>, available: &'a [String]) -> BTreeMap<String, &'a str> {
    let exact: BTreeSet<&str> = available.iter().map(String::as_str).collect();
    // Per landmark, the file's markers with the surest reading of it ([`parse_ranked`]).
    type Surest<'n> = (u8, Vec<&'n str>);
    let mut by_landmark: BTreeMap<(Option<Side>, Landmark), Surest<'_>> = BTreeMap::new();
    for a in available {
        if let Some((side, l, rank)) = parse_ranked(a) {
            let e = by_landmark.entry((side, l)).or_insert((rank, Vec::new()));
            if rank < e.0 {
                *e = (rank, Vec::new());
            }
            if rank == e.0 {
                e.1.push(a);
            }
        }
    }
    let mut out = BTreeMap::new();
    for w in wanted {
        if exact.contains(w) {
            continue;
        }
        if let Some(key) = parse(w) {
            if let Some([one]) = by_landmark.get(&key).map(|(_, v)| v.as_slice()) {
                out.insert((*w).to_string(), *one);
            }
            continue;
        }
        let key = loose_key(w);
        let same: Vec<&str> = available.iter().map(String::as_str).filter(|a| loose_key(a) == key).collect();
        if let [one] = same.as_slice() {
            out.insert((*w).to_string(), *one);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(name: &str) -> Option<(Option<Side>, Landmark)> {
        parse(name)
    }

    #[test]
    fn sides_as_prefix_or_suffix_with_or_without_separators() {
        let right_asis = Some((Some(Side::Right), Landmark::Asis));
        for n in [
            "R_IAS",
            "RASIS",
            "RASI",
            "r.asis",
            "ASIS_R",
            "Right ASIS",
            "RightASIS",
            "asis right",
            "R-ASIS",
            "ASISR",
            "Rt_ASIS",
            "Subject01:RASI",
        ] {
            assert_eq!(p(n), right_asis, "{n}");
        }
        let left_heel = Some((Some(Side::Left), Landmark::Heel));
        for n in ["L_FCC", "LHEE", "left heel", "L.Heel", "CAL_L", "LeftCAL", "lcal", "HEEL.L"] {
            assert_eq!(p(n), left_heel, "{n}");
        }
    }

    #[test]
    fn aliases_of_the_knee_ankle_and_foot_landmarks() {
        let r = Some(Side::Right);
        assert_eq!(p("R_FLE"), Some((r, Landmark::LateralEpicondyle)));
        assert_eq!(p("RLFE"), Some((r, Landmark::LateralEpicondyle)));
        assert_eq!(p("RKNE"), Some((r, Landmark::LateralEpicondyle)));
        assert_eq!(p("R.Knee"), Some((r, Landmark::LateralEpicondyle)));
        assert_eq!(p("R_FME"), Some((r, Landmark::MedialEpicondyle)));
        assert_eq!(p("RKNM"), Some((r, Landmark::MedialEpicondyle)));
        assert_eq!(p("R.MKnee"), Some((r, Landmark::MedialEpicondyle)));
        assert_eq!(p("RLMAL"), Some((r, Landmark::LateralMalleolus)));
        assert_eq!(p("R_FAL"), Some((r, Landmark::LateralMalleolus)));
        assert_eq!(p("RANK"), Some((r, Landmark::LateralMalleolus)));
        assert_eq!(p("RMMAL"), Some((r, Landmark::MedialMalleolus)));
        assert_eq!(p("R_TAM"), Some((r, Landmark::MedialMalleolus)));
        assert_eq!(p("R_MT1"), Some((r, Landmark::Metatarsal1)));
        assert_eq!(p("RFM1"), Some((r, Landmark::Metatarsal1)));
        assert_eq!(p("R MT5"), Some((r, Landmark::Metatarsal5)));
        assert_eq!(p("R_FM5"), Some((r, Landmark::Metatarsal5)));
        assert_eq!(p("RTOE"), Some((r, Landmark::Metatarsal2)));
        assert_eq!(p("R_PSIS"), Some((r, Landmark::Psis)));
        assert_eq!(p("RIPS"), Some((r, Landmark::Psis)));
        // OpenSim's Gait2354 names: the side first, the lateral/medial word last.
        assert_eq!(p("R.Knee.Lat"), Some((r, Landmark::LateralEpicondyle)));
        assert_eq!(p("R.Knee.Med"), Some((r, Landmark::MedialEpicondyle)));
        assert_eq!(p("R.Ankle.Lat"), Some((r, Landmark::LateralMalleolus)));
        assert_eq!(p("R.Ankle.Med"), Some((r, Landmark::MedialMalleolus)));
        assert_eq!(p("V.Sacral"), Some((None, Landmark::Sacrum)));
    }

    #[test]
    fn midline_landmarks_have_no_side_and_bilateral_ones_need_one() {
        assert_eq!(p("CV7"), Some((None, Landmark::C7)));
        assert_eq!(p("c7"), Some((None, Landmark::C7)));
        assert_eq!(p("STRN"), Some((None, Landmark::Xiphoid)));
        assert_eq!(p("SACR"), Some((None, Landmark::Sacrum)));
        assert_eq!(p("SNJ"), Some((None, Landmark::JugularNotch)));
        assert_eq!(p("TV8"), Some((None, Landmark::T8)));
        // A knee marker without a side cannot be placed.
        assert_eq!(p("KNE"), None);
        assert_eq!(p("ASIS"), None);
        // Wands are marker places, not landmarks, but Helen Hayes labs name them alike.
        assert_eq!(p("RTHI"), Some((Some(Side::Right), Landmark::ThighWand)));
        assert_eq!(p("L.Shank"), Some((Some(Side::Left), Landmark::ShankWand)));
        // A side letter glued after the stem, in a name that starts with a side letter too.
        assert_eq!(p("LFEL"), Some((Some(Side::Left), Landmark::LateralEpicondyle)));
        assert_eq!(p("RSPR"), Some((Some(Side::Right), Landmark::RadialStyloid)));
        // Not landmarks.
        assert_eq!(p("R.TH1"), None);
        assert_eq!(p(""), None);
        assert_eq!(p("___"), None);
    }

    #[test]
    fn match_names_maps_missing_names_only_and_skips_ambiguity() {
        let file: Vec<String> =
            ["RASIS", "LASIS", "R.PSIS", "L_PSIS", "RHEE", "RHeel", "CV7"].iter().map(|s| s.to_string()).collect();
        let wanted: BTreeSet<&str> = ["R_IAS", "L_IAS", "R_IPS", "L_IPS", "R_FCC", "C7", "CV7"].into();
        let m = match_names(&wanted, &file);
        assert_eq!(m.get("R_IAS"), Some(&"RASIS"));
        assert_eq!(m.get("L_IAS"), Some(&"LASIS"));
        assert_eq!(m.get("R_IPS"), Some(&"R.PSIS"));
        assert_eq!(m.get("L_IPS"), Some(&"L_PSIS"));
        assert_eq!(m.get("C7"), Some(&"CV7"));
        // Present exactly: not mapped. Two heels: ambiguous, not mapped.
        assert!(!m.contains_key("CV7"));
        assert!(!m.contains_key("R_FCC"));

        // Names that are no landmark (ISB scapula and hand points, PiG head markers): equal but
        // for case, separators and a side word; a glued side letter is not split.
        let file: Vec<String> =
            ["r_sia", "SIA.L", "Right HM2", "LeftHM5", "rfhd", "R_X", "R.x"].iter().map(|s| s.to_string()).collect();
        let wanted: BTreeSet<&str> = ["R_SIA", "L_SIA", "R_HM2", "L_HM5", "RFHD", "R_X", "R_SRS", "RSIA"].into();
        let m = match_names(&wanted, &file);
        assert_eq!(m.get("R_SIA"), Some(&"r_sia"));
        assert_eq!(m.get("L_SIA"), Some(&"SIA.L"));
        assert_eq!(m.get("R_HM2"), Some(&"Right HM2"));
        assert_eq!(m.get("L_HM5"), Some(&"LeftHM5"));
        assert_eq!(m.get("RFHD"), Some(&"rfhd"));
        assert!(!m.contains_key("R_X"), "present exactly");

        // Two markers read as one landmark: the surer reading wins (a separate side token over a
        // glued one, glued before the stem over after it); equally sure ones stay ambiguous.
        let file: Vec<String> =
            ["LKNE", "LFEL", "l_kne", "RKNE", "RFEL", "R_HEE", "RHEE"].iter().map(|s| s.to_string()).collect();
        let wanted: BTreeSet<&str> = ["L_FLE", "R_FLE", "R_FCC"].into();
        let m = match_names(&wanted, &file);
        assert_eq!(m.get("L_FLE"), Some(&"l_kne"));
        assert_eq!(m.get("R_FLE"), Some(&"RKNE"));
        assert_eq!(m.get("R_FCC"), Some(&"R_HEE"));
        let file: Vec<String> = ["LHEE", "LCAL"].iter().map(|s| s.to_string()).collect();
        assert!(match_names(&["L_FCC"].into(), &file).is_empty(), "two equally sure heels");
        assert!(!m.contains_key("R_SRS") && !m.contains_key("RSIA"), "{m:?}");
    }
}

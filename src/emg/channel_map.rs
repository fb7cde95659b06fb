//! The one EMG channel → muscle map: which muscle, on which side, an analog channel records,
//! from its name as labs write it.
//!
//! **Names understood.** Abbreviations (`TA`, `SOL`, `MG`, `LG`, `GAS`, `VL`, `VM`, `RF`, `BF`,
//! `ST`, `SM`, `MH`, `GMAX`, `GMED`, …), clinical short names (`Tib Ant`, `Gast`, `Med Gastroc`,
//! `Hams`, `Rect`, `Vast Lat`, `Rec Fem`, `Semi Mem`, …) and full anatomical names
//! (`tibialis_anterior`, `gastrocnemius_medialis`, `semitendinosus`, `gluteus_medius`, …), in any
//! case, with spaces, underscores, dots, hyphens or camel case between the words, in any word
//! order. Words are compared after shortening to one spelling each (`gast`, `gastroc` and
//! `gastrocnemius` are one word; `med`, `medial`, `medialis` and `medius` another), so `Med
//! Gastroc`, `gastrocnemius_medialis` and `GastrocMed` are the same name. Vicon device suffixes
//! (`Delt_ant.EMG1`) and channel numbers are ignored.
//!
//! **Side.** A side word (`L`, `R`, `Left`, `Right`, `Lt`, `Rt`, any case) anywhere among the
//! words — so prefixes (`R_`, `L `, `Right`) and suffixes (`_R`, ` l`, `Left`) alike — or a side
//! letter glued to an abbreviation (`LTA`, `RGAS`) when the whole word is not itself a name
//! (`LG` is lateral gastrocnemius, not left G). A name with no side (Rajagopal's `SOL`, `GAS`,
//! …) is taken as the right side, and the result says the side was assumed ([`SideSource`]).
//!
//! **Muscles.** [`Muscle`] lists every muscle understood. Those the limb models have
//! ([`Muscle::model_muscle`]) are compared with them: gastrocnemius heads → `GAS` (the model
//! lumps both heads), vasti and quadriceps → `VAS` (lumped vasti), semitendinosus,
//! semimembranosus, medial and unqualified hamstrings → `SM` (the model's biarticular hip
//! extensor and knee flexor), biceps femoris and lateral hamstrings → `BFSH` (as the thesis
//! compared its biceps femoris EMG with BFSH), biceps brachii → `Blo`, triceps → `Tlo` (the lateral
//! head → `Tla`). The others (gluteus medius and minimus, adductors, peroneus, tibialis posterior,
//! trunk and shoulder muscles, …) are reported as muscles the models do not have, never dropped
//! or guessed into a model muscle.
//!
//! **Overrides.** `CHANNEL=MUSCLE` or `CHANNEL=side/MUSCLE` entries (`validate emg --map`,
//! `activation.emg_map`) replace the built-in reading of the channels they name; `MUSCLE` is
//! read by the same rules (`EMG 3=Tib Ant`, `X=left/GMED`, `Pin 2=L_VL`).

use std::collections::BTreeMap;
use std::sync::OnceLock;

use crate::body::segments::Side;

/// A muscle an EMG channel can record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Muscle {
    // Muscles of the limb models (METHODS.md §4).
    Soleus,
    Gastrocnemius,
    TibialisAnterior,
    Vasti,
    RectusFemoris,
    GluteusMaximus,
    Iliopsoas,
    MedialHamstrings,
    BicepsFemoris,
    DeltoidAnterior,
    DeltoidPosterior,
    Brachialis,
    TricepsLateral,
    BicepsBrachii,
    TricepsLong,
    // Muscles the models do not have.
    GluteusMedius,
    GluteusMinimus,
    Adductors,
    Peroneus,
    TibialisPosterior,
    ExtensorDigitorumLongus,
    TensorFasciaeLatae,
    Sartorius,
    Gracilis,
    ErectorSpinae,
    RectusAbdominis,
    ExternalOblique,
    InternalOblique,
    LatissimusDorsi,
    Trapezius,
    PectoralisMajor,
    Deltoid,
    DeltoidMiddle,
    Brachioradialis,
    Supraspinatus,
    Infraspinatus,
    Subscapularis,
    FlexorCarpiRadialis,
    FlexorCarpiUlnaris,
    ExtensorCarpiRadialis,
    ExtensorCarpiUlnaris,
}

/// The joint a muscle is mostly measured at (the fatigue model's joint-specific rates).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Region {
    Hip,
    Knee,
    Ankle,
    Trunk,
    Shoulder,
    Elbow,
    Wrist,
}

impl Muscle {
    /// Every muscle, in declaration order.
    pub const ALL: [Muscle; 41] = [
        Muscle::Soleus,
        Muscle::Gastrocnemius,
        Muscle::TibialisAnterior,
        Muscle::Vasti,
        Muscle::RectusFemoris,
        Muscle::GluteusMaximus,
        Muscle::Iliopsoas,
        Muscle::MedialHamstrings,
        Muscle::BicepsFemoris,
        Muscle::DeltoidAnterior,
        Muscle::DeltoidPosterior,
        Muscle::Brachialis,
        Muscle::TricepsLateral,
        Muscle::BicepsBrachii,
        Muscle::TricepsLong,
        Muscle::GluteusMedius,
        Muscle::GluteusMinimus,
        Muscle::Adductors,
        Muscle::Peroneus,
        Muscle::TibialisPosterior,
        Muscle::ExtensorDigitorumLongus,
        Muscle::TensorFasciaeLatae,
        Muscle::Sartorius,
        Muscle::Gracilis,
        Muscle::ErectorSpinae,
        Muscle::RectusAbdominis,
        Muscle::ExternalOblique,
        Muscle::InternalOblique,
        Muscle::LatissimusDorsi,
        Muscle::Trapezius,
        Muscle::PectoralisMajor,
        Muscle::Deltoid,
        Muscle::DeltoidMiddle,
        Muscle::Brachioradialis,
        Muscle::Supraspinatus,
        Muscle::Infraspinatus,
        Muscle::Subscapularis,
        Muscle::FlexorCarpiRadialis,
        Muscle::FlexorCarpiUlnaris,
        Muscle::ExtensorCarpiRadialis,
        Muscle::ExtensorCarpiUlnaris,
    ];

    /// The limb models' muscle this one is compared with (`SOL`, `GAS`, `TA`, `VAS`, `RF`,
    /// `GMAX`, `IL`, `SM`, `BFSH`, `Da`, `Dp`, `Br`, `Tla`, `Blo`, `Tlo`); `None` for a muscle
    /// the models do not have.
    pub fn model_muscle(self) -> Option<&'static str> {
        Some(match self {
            Muscle::Soleus => "SOL",
            Muscle::Gastrocnemius => "GAS",
            Muscle::TibialisAnterior => "TA",
            Muscle::Vasti => "VAS",
            Muscle::RectusFemoris => "RF",
            Muscle::GluteusMaximus => "GMAX",
            Muscle::Iliopsoas => "IL",
            Muscle::MedialHamstrings => "SM",
            Muscle::BicepsFemoris => "BFSH",
            Muscle::DeltoidAnterior => "Da",
            Muscle::DeltoidPosterior => "Dp",
            Muscle::Brachialis => "Br",
            Muscle::TricepsLateral => "Tla",
            Muscle::BicepsBrachii => "Blo",
            Muscle::TricepsLong => "Tlo",
            _ => return None,
        })
    }

    /// Short name: the model muscle's for the models' muscles, else a usual abbreviation
    /// (`GMED`, `ADD`, `PER`, `TP`, …).
    pub fn abbreviation(self) -> &'static str {
        if let Some(m) = self.model_muscle() {
            return m;
        }
        match self {
            Muscle::GluteusMedius => "GMED",
            Muscle::GluteusMinimus => "GMIN",
            Muscle::Adductors => "ADD",
            Muscle::Peroneus => "PER",
            Muscle::TibialisPosterior => "TP",
            Muscle::ExtensorDigitorumLongus => "EDL",
            Muscle::TensorFasciaeLatae => "TFL",
            Muscle::Sartorius => "SART",
            Muscle::Gracilis => "GRA",
            Muscle::ErectorSpinae => "ES",
            Muscle::RectusAbdominis => "RA",
            Muscle::ExternalOblique => "EO",
            Muscle::InternalOblique => "IO",
            Muscle::LatissimusDorsi => "LD",
            Muscle::Trapezius => "TRAP",
            Muscle::PectoralisMajor => "PEC",
            Muscle::Deltoid => "DELT",
            Muscle::DeltoidMiddle => "DM",
            Muscle::Brachioradialis => "BRD",
            Muscle::Supraspinatus => "SUPRA",
            Muscle::Infraspinatus => "INFRA",
            Muscle::Subscapularis => "SUBSCAP",
            Muscle::FlexorCarpiRadialis => "FCR",
            Muscle::FlexorCarpiUlnaris => "FCU",
            Muscle::ExtensorCarpiRadialis => "ECR",
            Muscle::ExtensorCarpiUlnaris => "ECU",
            // The models' muscles returned above.
            _ => "",
        }
    }

    /// Anatomical name, for messages and reports.
    pub fn full_name(self) -> &'static str {
        match self {
            Muscle::Soleus => "soleus",
            Muscle::Gastrocnemius => "gastrocnemius",
            Muscle::TibialisAnterior => "tibialis anterior",
            Muscle::Vasti => "vasti",
            Muscle::RectusFemoris => "rectus femoris",
            Muscle::GluteusMaximus => "gluteus maximus",
            Muscle::Iliopsoas => "iliopsoas",
            Muscle::MedialHamstrings => "medial hamstrings",
            Muscle::BicepsFemoris => "biceps femoris",
            Muscle::DeltoidAnterior => "anterior deltoid",
            Muscle::DeltoidPosterior => "posterior deltoid",
            Muscle::Brachialis => "brachialis",
            Muscle::TricepsLateral => "triceps lateral head",
            Muscle::BicepsBrachii => "biceps brachii",
            Muscle::TricepsLong => "triceps brachii",
            Muscle::GluteusMedius => "gluteus medius",
            Muscle::GluteusMinimus => "gluteus minimus",
            Muscle::Adductors => "adductors",
            Muscle::Peroneus => "peroneus",
            Muscle::TibialisPosterior => "tibialis posterior",
            Muscle::ExtensorDigitorumLongus => "extensor digitorum longus",
            Muscle::TensorFasciaeLatae => "tensor fasciae latae",
            Muscle::Sartorius => "sartorius",
            Muscle::Gracilis => "gracilis",
            Muscle::ErectorSpinae => "erector spinae",
            Muscle::RectusAbdominis => "rectus abdominis",
            Muscle::ExternalOblique => "external oblique",
            Muscle::InternalOblique => "internal oblique",
            Muscle::LatissimusDorsi => "latissimus dorsi",
            Muscle::Trapezius => "trapezius",
            Muscle::PectoralisMajor => "pectoralis major",
            Muscle::Deltoid => "deltoid",
            Muscle::DeltoidMiddle => "middle deltoid",
            Muscle::Brachioradialis => "brachioradialis",
            Muscle::Supraspinatus => "supraspinatus",
            Muscle::Infraspinatus => "infraspinatus",
            Muscle::Subscapularis => "subscapularis",
            Muscle::FlexorCarpiRadialis => "flexor carpi radialis",
            Muscle::FlexorCarpiUlnaris => "flexor carpi ulnaris",
            Muscle::ExtensorCarpiRadialis => "extensor carpi radialis",
            Muscle::ExtensorCarpiUlnaris => "extensor carpi ulnaris",
        }
    }

    /// The joint the muscle is mostly measured at: biarticular muscles go to the joint of the
    /// task they are usually measured in (hamstrings and rectus femoris → knee, gastrocnemius →
    /// ankle, biceps and triceps → elbow); hip muscles → hip.
    pub fn region(self) -> Region {
        use Muscle::*;
        match self {
            Soleus | Gastrocnemius | TibialisAnterior | Peroneus | TibialisPosterior | ExtensorDigitorumLongus => {
                Region::Ankle
            }
            Vasti | RectusFemoris | MedialHamstrings | BicepsFemoris => Region::Knee,
            GluteusMaximus | Iliopsoas | GluteusMedius | GluteusMinimus | Adductors | TensorFasciaeLatae
            | Sartorius | Gracilis => Region::Hip,
            ErectorSpinae | RectusAbdominis | ExternalOblique | InternalOblique => Region::Trunk,
            DeltoidAnterior | DeltoidPosterior | LatissimusDorsi | Trapezius | PectoralisMajor | Deltoid
            | DeltoidMiddle | Supraspinatus | Infraspinatus | Subscapularis => Region::Shoulder,
            Brachialis | TricepsLateral | BicepsBrachii | TricepsLong | Brachioradialis => Region::Elbow,
            FlexorCarpiRadialis | FlexorCarpiUlnaris | ExtensorCarpiRadialis | ExtensorCarpiUlnaris => Region::Wrist,
        }
    }

    /// The names a channel may carry for this muscle (read with the module's word rules, so
    /// each also stands for its other spellings, cases and word orders).
    fn aliases(self) -> &'static [&'static str] {
        use Muscle::*;
        match self {
            Soleus => &["sol", "soleus"],
            Gastrocnemius => &[
                "gas",
                "gastrocnemius",
                "gl",
                "gm",
                "mg",
                "lg",
                "gal",
                "gam",
                "gaslat",
                "gasmed",
                "mgas",
                "gastrocmed",
                "gastroclat",
                "gastrocnemius medialis",
                "gastrocnemius lateralis",
                "gastrocnemius medial head",
                "gastrocnemius lateral head",
                "medgas",
                "latgas",
            ],
            TibialisAnterior => &["ta", "tibant", "tibialis anterior", "tibialis", "tibialisanterior"],
            Vasti => &[
                "vas",
                "vl",
                "vm",
                "vi",
                "vmo",
                "vastus lateralis",
                "vastus medialis",
                "vastus intermedius",
                "vast int",
                "vastus medialis obliquus",
                "vaslat",
                "vasmed",
                "vasint",
                "quad",
                "quads",
                "quadriceps",
            ],
            RectusFemoris => &["rf", "ref", "rect", "rectus femoris", "recfem", "rectfem", "rectus"],
            GluteusMaximus => &["gmax", "glmax", "glutmax", "gluteus maximus", "gmx"],
            Iliopsoas => &["il", "ilio", "iliopsoas", "iliacus", "psoas", "ilps", "psoas major"],
            MedialHamstrings => &[
                "sm",
                "st",
                "mh",
                "semt",
                "semitendinosus",
                "semimembranosus",
                "semi ten",
                "semi tend",
                "semi mem",
                "semi memb",
                "semiten",
                "semitend",
                "semimem",
                "semimemb",
                "medial hamstrings",
                "mham",
                "mhams",
                "hams",
                "hamstrings",
            ],
            BicepsFemoris => &[
                "bf",
                "bfl",
                "bfs",
                "bfsh",
                "bflh",
                "biceps femoris",
                "bifem",
                "bifemlh",
                "bifemsh",
                "biceps femoris long head",
                "biceps femoris short head",
                "lh",
                "lateral hamstrings",
            ],
            DeltoidAnterior => &["da", "deltoid anterior", "adelt", "deltant", "ad"],
            DeltoidPosterior => &["dp", "deltoid posterior", "pdelt", "deltpost", "pd"],
            Brachialis => &["br", "brachialis", "brach"],
            TricepsLateral => &["tla", "triceps lateral", "triceps lateral head", "trilat"],
            BicepsBrachii => {
                &["blo", "bic", "bb", "biceps", "biceps brachii", "biceps long", "biceps brachii long head"]
            }
            TricepsLong => &["tlo", "tb", "triceps", "triceps brachii", "triceps long", "triceps long head", "trilong"],
            GluteusMedius => &["gmed", "glmed", "glutmed", "gluteus medius", "gmd"],
            GluteusMinimus => &["gmin", "glmin", "glutmin", "gluteus minimus"],
            Adductors => &[
                "add",
                "addl",
                "addm",
                "addb",
                "adl",
                "adm",
                "addmag",
                "addlong",
                "adductor longus",
                "adductor magnus",
                "adductor brevis",
                "adductors",
            ],
            Peroneus => &[
                "pl",
                "pb",
                "pe",
                "peroneus",
                "peroneus longus",
                "peroneus brevis",
                "perl",
                "perb",
                "perlong",
                "perbrev",
                "fibularis",
                "fibularis longus",
                "fibularis brevis",
            ],
            TibialisPosterior => &["tp", "tibpost", "tibialis posterior"],
            ExtensorDigitorumLongus => &["edl", "extensor digitorum longus"],
            TensorFasciaeLatae => &["tfl", "tensor fasciae latae", "tensor fascia latae", "tensor"],
            Sartorius => &["sart", "sar", "sartorius"],
            Gracilis => &["gra", "grac", "gracilis"],
            ErectorSpinae => &["es", "ers", "erector", "erector spinae", "erectores", "lumbar erector spinae"],
            RectusAbdominis => &["ra", "rab", "rectus abdominis", "rect abd", "recabd"],
            ExternalOblique => &["eo", "external oblique", "ext obl", "extobl", "obliquus externus"],
            InternalOblique => &["io", "internal oblique", "int obl", "intobl", "obliquus internus"],
            LatissimusDorsi => &["ld", "latissimus dorsi", "latissimus", "latdorsi"],
            Trapezius => &["trap", "trapezius", "utrap", "upper trapezius", "uptrap"],
            PectoralisMajor => &["pec", "pect", "pectoralis", "pectoralis major", "pecmaj"],
            Deltoid => &["delt", "deltoid"],
            DeltoidMiddle => &["dm", "deltoid middle", "deltmed", "mdelt", "deltoid lateral"],
            Brachioradialis => &["brd", "brachioradialis", "brachiorad"],
            Supraspinatus => &["supra", "supraspinatus"],
            Infraspinatus => &["infra", "infraspinatus"],
            Subscapularis => &["subscap", "subscapularis"],
            FlexorCarpiRadialis => &["fcr", "flexor carpi radialis"],
            FlexorCarpiUlnaris => &["fcu", "flexor carpi ulnaris"],
            ExtensorCarpiRadialis => {
                &["ecr", "ecrl", "ecrb", "extensor carpi radialis", "extensor carpi radialis longus"]
            }
            ExtensorCarpiUlnaris => &["ecu", "extensor carpi ulnaris"],
        }
    }
}

/// One spelling per word: the shortened forms labs use map to the anatomical word.
fn canonical_word(w: &str) -> &str {
    match w {
        "med" | "medial" | "medialis" | "medius" | "middle" => "medial",
        "lat" | "lateral" | "lateralis" => "lateral",
        "ant" | "anterior" | "anterioris" => "anterior",
        "post" | "posterior" => "posterior",
        "gast" | "gastroc" | "gastrocnemius" | "gastrocnemio" | "gas" | "gastr" => "gastrocnemius",
        "tib" | "tibial" | "tibialis" => "tibialis",
        "vast" | "vastus" | "vasti" => "vastus",
        "rect" | "rectus" | "rec" => "rectus",
        "fem" | "femoris" => "femoris",
        "glut" | "glute" | "gluteus" | "gluteal" => "gluteus",
        "max" | "maximus" => "maximus",
        "min" | "minimus" => "minimus",
        "ham" | "hams" | "hamstring" | "hamstrings" | "hamst" => "hamstrings",
        "add" | "adductor" | "adduct" => "adductor",
        "per" | "pero" | "peron" | "peroneus" | "peroneal" | "peroneals" | "fib" | "fibularis" => "peroneus",
        "long" | "longus" => "longus",
        "brev" | "brevis" => "brevis",
        "mag" | "magnus" => "magnus",
        "sol" | "soleus" => "soleus",
        "bi" | "bic" | "biceps" => "biceps",
        "tri" | "tric" | "triceps" => "triceps",
        "ten" | "tend" | "tendinosus" => "tendinosus",
        "mem" | "memb" | "membranosus" => "membranosus",
        "delt" | "deltoid" | "deltoideus" => "deltoid",
        "int" | "intermedius" => "intermedius",
        "obl" | "oblique" | "obliquus" => "oblique",
        "abd" | "abdominis" => "abdominis",
        "brach" | "brachii" => "brachii",
        "quadriceps" | "quad" | "quads" => "quadriceps",
        "semiten" | "semitend" | "semitendinosus" => "semitendinosus",
        "semimem" | "semimemb" | "semimembranosus" => "semimembranosus",
        "head" | "muscle" | "musculus" | "m" => "",
        other => other,
    }
}

/// Lower-case words of a name: split at anything not a letter or digit, between letters and
/// digits, and (with `camel`) between a lower-case and an upper-case letter.
fn words(name: &str, camel: bool) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut prev: Option<char> = None;
    for c in name.chars() {
        let split = match prev {
            _ if !c.is_alphanumeric() => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
                prev = None;
                continue;
            }
            None => false,
            Some(p) => (p.is_ascii_digit() != c.is_ascii_digit()) || (camel && p.is_lowercase() && c.is_uppercase()),
        };
        if split && !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
        cur.extend(c.to_lowercase());
        prev = Some(c);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// The lookup key of a word list: canonical words, empty ones dropped, sorted, space-joined.
fn key_of(ws: &[String]) -> String {
    let mut c: Vec<&str> = ws.iter().map(|w| canonical_word(w)).filter(|w| !w.is_empty()).collect();
    c.sort_unstable();
    c.join(" ")
}

/// Every alias key → its muscle.
fn table() -> &'static BTreeMap<String, Muscle> {
    static TABLE: OnceLock<BTreeMap<String, Muscle>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = BTreeMap::new();
        for m in Muscle::ALL {
            for a in m.aliases() {
                t.insert(key_of(&words(a, false)), m);
            }
        }
        t
    })
}

fn lookup(ws: &[String]) -> Option<Muscle> {
    if ws.is_empty() {
        return None;
    }
    table().get(&key_of(ws)).copied()
}

fn side_word(w: &str) -> Option<Side> {
    match w {
        "l" | "left" | "lt" | "lft" => Some(Side::Left),
        "r" | "right" | "rt" | "rgt" => Some(Side::Right),
        _ => None,
    }
}

/// Words that carry no muscle: device suffixes (`EMG1`) and numbers.
fn is_noise_word(w: &str) -> bool {
    w == "emg" || w.chars().all(|c| c.is_ascii_digit())
}

/// The side words of `ws` removed; the side they name (`None` when none, or both).
fn take_side(ws: &mut Vec<String>) -> Option<Side> {
    let sides: Vec<Side> = ws.iter().filter_map(|w| side_word(w)).collect();
    ws.retain(|w| side_word(w).is_none());
    match sides.as_slice() {
        [first, rest @ ..] if rest.iter().all(|s| s == first) => Some(*first),
        _ => None,
    }
}

/// A side letter or word glued to the front of a one-word name (`LTA`, `rightgas`), when the
/// whole word is not itself a name.
fn glued_side(ws: &[String]) -> Option<(Side, Muscle)> {
    let [one] = ws else { return None };
    if lookup(ws).is_some() {
        return None;
    }
    for (prefix, side) in [("left", Side::Left), ("right", Side::Right), ("l", Side::Left), ("r", Side::Right)] {
        if let Some(rest) = one.strip_prefix(prefix).filter(|r| r.len() >= 2)
            && let Some(m) = lookup(&[rest.to_string()])
        {
            return Some((side, m));
        }
    }
    None
}

/// The side (when the name gives one) and the muscle of a channel name; `None` when the name
/// names no muscle this module knows.
pub fn parse_channel_name(name: &str) -> Option<(Option<Side>, Muscle)> {
    for camel in [false, true] {
        let mut ws: Vec<String> = words(name, camel).into_iter().filter(|w| !is_noise_word(w)).collect();
        let side = take_side(&mut ws);
        if let Some(m) = lookup(&ws) {
            return Some((side, m));
        }
        if side.is_none()
            && let Some((s, m)) = glued_side(&ws)
        {
            return Some((Some(s), m));
        }
    }
    None
}

/// The side a channel name gives, whatever it records (`L Spare` → left, `Pin 3` → none).
pub fn side_of_name(name: &str) -> Option<Side> {
    if let Some((side, _)) = parse_channel_name(name) {
        return side;
    }
    let mut ws = words(name, true);
    take_side(&mut ws)
}

/// A generic input that may carry an electrode though its name names no muscle: `Pin 3`,
/// `Channel_08`, `CH13`, `Sensor 12`, `Voltage.4`, `Analog 2`, `AI 5`, `EMG7`, `EMG`, and an EMG
/// system's spare inputs (`R Spare`, `Spare 2`).
pub fn is_generic_input(name: &str) -> bool {
    let mut ws = words(name, false);
    take_side(&mut ws);
    let has_digit = ws.iter().any(|w| w.chars().all(|c| c.is_ascii_digit()));
    let letters: Vec<&String> = ws.iter().filter(|w| !w.chars().all(|c| c.is_ascii_digit())).collect();
    match letters.as_slice() {
        [w] if w.as_str() == "spare" || w.as_str() == "emg" => true,
        [w] => has_digit && matches!(w.as_str(), "pin" | "channel" | "ch" | "sensor" | "voltage" | "analog" | "ai"),
        [a, b] => a.as_str() == "sensor" && b.as_str() == "emg" || a.as_str() == "emg" && b.as_str() == "spare",
        _ => false,
    }
}

/// Where the side of a mapping comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SideSource {
    /// The channel name says it.
    Name,
    /// An override entry says it.
    Configured,
    /// Neither does: taken as the right side.
    Assumed,
}

/// What a channel records.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelMuscle {
    pub channel: String,
    pub side: Side,
    pub side_from: SideSource,
    pub muscle: Muscle,
    /// From an override entry rather than the name.
    pub configured: bool,
}

impl ChannelMuscle {
    /// The limb models' muscle compared with this channel (`None`: not in the models).
    pub fn model_muscle(&self) -> Option<&'static str> {
        self.muscle.model_muscle()
    }
}

/// A bad override entry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapError {
    #[error("EMG map entry {entry:?}: expected CHANNEL=MUSCLE or CHANNEL=side/MUSCLE")]
    Syntax { entry: String },
    #[error("EMG map entry {entry:?}: side must be left or right, got {side:?}")]
    Side { entry: String, side: String },
    #[error(
        "EMG map entry {entry:?}: unknown muscle {muscle:?} (use a model muscle: SOL, GAS, TA, VAS, RF, GMAX, IL, SM, BFSH, Da, Dp, Br, Tla, Blo, Tlo; or a name such as GMED, Tib Ant, gluteus_medius)"
    )]
    Muscle { entry: String, muscle: String },
}

/// The map: the built-in name rules with override entries on top.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChannelMap {
    overrides: Vec<ChannelMuscle>,
}

impl ChannelMap {
    /// The built-in rules only.
    pub fn builtin() -> Self {
        Self::default()
    }

    /// The built-in rules with `entries` (`CHANNEL=MUSCLE`, `CHANNEL=side/MUSCLE`) on top; a
    /// later entry for the same channel replaces an earlier one. Without `side/`, the side is the
    /// one `MUSCLE` or the channel name gives, else right.
    pub fn with_overrides(entries: &[String]) -> Result<Self, MapError> {
        let mut overrides: Vec<ChannelMuscle> = Vec::new();
        for e in entries {
            let (channel, target) = e.split_once('=').ok_or_else(|| MapError::Syntax { entry: e.clone() })?;
            let channel = channel.trim();
            let target = target.trim();
            if channel.is_empty() || target.is_empty() {
                return Err(MapError::Syntax { entry: e.clone() });
            }
            let (side, muscle_name) = match target.split_once('/') {
                Some((s, m)) => {
                    let side = match s.trim().to_ascii_lowercase().as_str() {
                        "left" | "l" => Side::Left,
                        "right" | "r" => Side::Right,
                        other => return Err(MapError::Side { entry: e.clone(), side: other.to_string() }),
                    };
                    (Some(side), m.trim())
                }
                None => (None, target),
            };
            let (named_side, muscle) = parse_channel_name(muscle_name)
                .ok_or_else(|| MapError::Muscle { entry: e.clone(), muscle: muscle_name.to_string() })?;
            let (side, side_from) = match side.or(named_side) {
                Some(s) => (s, SideSource::Configured),
                None => match side_of_name(channel) {
                    Some(s) => (s, SideSource::Name),
                    None => (Side::Right, SideSource::Assumed),
                },
            };
            overrides.retain(|o| o.channel != channel);
            overrides.push(ChannelMuscle { channel: channel.to_string(), side, side_from, muscle, configured: true });
        }
        Ok(Self { overrides })
    }

    /// What `channel` records: the override naming it, else the built-in reading of its name;
    /// `None` when neither names a muscle.
    pub fn map(&self, channel: &str) -> Option<ChannelMuscle> {
        if let Some(o) = self.overrides.iter().find(|o| o.channel == channel) {
            return Some(o.clone());
        }
        let (side, muscle) = parse_channel_name(channel)?;
        let (side, side_from) = match side {
            Some(s) => (s, SideSource::Name),
            None => (Side::Right, SideSource::Assumed),
        };
        Some(ChannelMuscle { channel: channel.to_string(), side, side_from, muscle, configured: false })
    }

    /// Whether an override names `channel`.
    pub fn overrides(&self, channel: &str) -> bool {
        self.overrides.iter().any(|o| o.channel == channel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Muscle::*;

    fn p(name: &str) -> Option<(Option<Side>, Muscle)> {
        parse_channel_name(name)
    }

    #[test]
    fn no_alias_names_two_muscles() {
        let mut seen: BTreeMap<String, Muscle> = BTreeMap::new();
        for m in Muscle::ALL {
            for a in m.aliases() {
                let k = key_of(&words(a, false));
                assert!(!k.is_empty(), "{a}");
                if let Some(other) = seen.insert(k.clone(), m) {
                    assert_eq!(other, m, "alias {a:?} (key {k:?}) names {other:?} and {m:?}");
                }
                // Each alias reads back as its muscle, with and without a side.
                assert_eq!(p(a), Some((None, m)), "{a}");
                assert_eq!(p(&format!("R_{a}")), Some((Some(Side::Right), m)), "R_{a}");
                assert_eq!(p(&format!("{a} L")), Some((Some(Side::Left), m)), "{a} L");
                assert_eq!(p(&format!("Left {}", a.to_ascii_uppercase())), Some((Some(Side::Left), m)), "{a}");
            }
        }
        // Every muscle has a distinct abbreviation that reads back as itself.
        let mut abbr: Vec<&str> = Muscle::ALL.iter().map(|m| m.abbreviation()).collect();
        for m in Muscle::ALL {
            assert_eq!(p(m.abbreviation()), Some((None, m)), "{}", m.abbreviation());
        }
        abbr.sort_unstable();
        abbr.dedup();
        assert_eq!(abbr.len(), Muscle::ALL.len());
    }

    #[test]
    fn abbreviations_of_the_brief() {
        for (n, m) in [
            ("TA", TibialisAnterior),
            ("SOL", Soleus),
            ("MG", Gastrocnemius),
            ("LG", Gastrocnemius),
            ("GAS", Gastrocnemius),
            ("GL", Gastrocnemius),
            ("VL", Vasti),
            ("VM", Vasti),
            ("RF", RectusFemoris),
            ("BF", BicepsFemoris),
            ("ST", MedialHamstrings),
            ("SM", MedialHamstrings),
            ("MH", MedialHamstrings),
            ("GMAX", GluteusMaximus),
            ("GMED", GluteusMedius),
            ("PE", Peroneus),
        ] {
            for case in [n.to_string(), n.to_ascii_lowercase()] {
                assert_eq!(p(&case), Some((None, m)), "{case}");
            }
        }
        // `LG` is lateral gastrocnemius, not a left `G`; `LTA` is a left TA.
        assert_eq!(p("LG"), Some((None, Gastrocnemius)));
        assert_eq!(p("LTA"), Some((Some(Side::Left), TibialisAnterior)));
        assert_eq!(p("RRF"), Some((Some(Side::Right), RectusFemoris)));
        assert_eq!(p("LGAS"), Some((Some(Side::Left), Gastrocnemius)));
        assert_eq!(p("LHams"), Some((Some(Side::Left), MedialHamstrings)));
        assert_eq!(p("RSemiMem"), Some((Some(Side::Right), MedialHamstrings)));
        assert_eq!(p("RightTA"), Some((Some(Side::Right), TibialisAnterior)));
        assert_eq!(p("leftsol"), Some((Some(Side::Left), Soleus)));
        assert_eq!(p("GMax"), Some((None, GluteusMaximus)));
        assert_eq!(p("GMed_R"), Some((Some(Side::Right), GluteusMedius)));
    }

    #[test]
    fn clinical_short_names() {
        let r = Some(Side::Right);
        let l = Some(Side::Left);
        for (n, side, m) in [
            ("R Gast", r, Gastrocnemius),
            ("L Tib Ant", l, TibialisAnterior),
            ("R Hams", r, MedialHamstrings),
            ("L Rect", l, RectusFemoris),
            ("R Tib Post", r, TibialisPosterior),
            ("Tib Ant", None, TibialisAnterior),
            ("Med Gastroc", None, Gastrocnemius),
            ("Lat Gastroc", None, Gastrocnemius),
            ("gastroc med", None, Gastrocnemius),
            ("Vast Lat", None, Vasti),
            ("Vast Med", None, Vasti),
            ("Rec Fem", None, RectusFemoris),
            ("Semi Mem", None, MedialHamstrings),
            ("Semi Ten", None, MedialHamstrings),
            ("Med Hams", None, MedialHamstrings),
            ("Lat Hams", None, BicepsFemoris),
            ("Bic Fem", None, BicepsFemoris),
            ("Glut Max", None, GluteusMaximus),
            ("Glut Med", None, GluteusMedius),
            ("Add Long", None, Adductors),
            ("Per Long", None, Peroneus),
            ("Peroneals", None, Peroneus),
            ("L_TibAnt", l, TibialisAnterior),
            ("TibAntR", r, TibialisAnterior),
            ("R.Gast", r, Gastrocnemius),
            ("Rt Vast Lat", r, Vasti),
            ("Lt-Hams", l, MedialHamstrings),
            ("Delt_ant.EMG1", None, DeltoidAnterior),
            ("Infra.EMG10", None, Infraspinatus),
            ("Subscap.EMG11", None, Subscapularis),
        ] {
            assert_eq!(p(n), Some((side, m)), "{n}");
        }
    }

    #[test]
    fn full_anatomical_names() {
        let r = Some(Side::Right);
        for (n, m) in [
            ("R_tibialis_anterior", TibialisAnterior),
            ("R_soleus", Soleus),
            ("R_gastrocnemius_medialis", Gastrocnemius),
            ("R_gastrocnemius_lateralis", Gastrocnemius),
            ("R_vastus_medialis", Vasti),
            ("R_vastus_lateralis", Vasti),
            ("R_rectus_femoris", RectusFemoris),
            ("R_semitendinosus", MedialHamstrings),
            ("R_semimembranosus", MedialHamstrings),
            ("R_biceps_femoris", BicepsFemoris),
            ("R_gluteus_maximus", GluteusMaximus),
            ("R_gluteus_medius", GluteusMedius),
            ("R_adductor_longus", Adductors),
            ("R_peroneus_longus", Peroneus),
            ("R_fibularis_brevis", Peroneus),
            ("R_tensor_fasciae_latae", TensorFasciaeLatae),
            ("R_tibialis_posterior", TibialisPosterior),
            ("R_erector_spinae", ErectorSpinae),
            ("R_rectus_abdominis", RectusAbdominis),
            ("R_latissimus_dorsi", LatissimusDorsi),
            ("R_biceps_brachii", BicepsBrachii),
            ("R_triceps_brachii", TricepsLong),
            ("R_deltoid_anterior", DeltoidAnterior),
        ] {
            assert_eq!(p(n), Some((r, m)), "{n}");
            // Other cases, separators, side placements.
            let words = &n[2..];
            for v in [
                n.to_ascii_uppercase(),
                format!("{words}_R"),
                format!("{words}_r"),
                format!("Right {}", words.replace('_', " ")),
                format!("{} right", words.replace('_', "-")),
                format!("r.{words}"),
            ] {
                assert_eq!(p(&v), Some((r, m)), "{v}");
            }
            assert_eq!(p(&format!("L_{words}")), Some((Some(Side::Left), m)), "L_{words}");
            assert_eq!(p(words), Some((None, m)), "{words}");
        }
        // Word order does not matter.
        assert_eq!(p("anterior tibialis"), Some((None, TibialisAnterior)));
        assert_eq!(p("medialis_gastrocnemius_L"), Some((Some(Side::Left), Gastrocnemius)));
    }

    #[test]
    fn not_muscles() {
        for n in [
            "",
            "Pin 1",
            "Voltage.3",
            "Channel_08",
            "Fx1",
            "Fz2",
            "Mx1",
            "R Spare",
            "L_Spare",
            "Sensor 12.EMG12",
            "EMG7",
            "LeftFootSwitch",
            "TAPIS 3",
            "Trigger",
            "med",
            "lateral",
            "L",
            "R_",
            "gluteus",
            "hamstringsx",
        ] {
            assert_eq!(p(n), None, "{n}");
        }
        // Both sides named: no side.
        assert_eq!(p("L_R_TA"), Some((None, TibialisAnterior)));
    }

    #[test]
    fn generic_inputs() {
        for n in [
            "Pin 3",
            "Channel_08",
            "CH13",
            "Sensor 12",
            "Voltage.4",
            "Analog 2",
            "AI 5",
            "EMG7",
            "EMG",
            "R Spare",
            "L_Spare",
            "Spare 2",
            "Sensor 12.EMG12",
        ] {
            assert!(is_generic_input(n), "{n}");
        }
        for n in ["R Gast", "Fx1", "Pin", "Trigger", "LeftFootSwitch", "TAPIS 3", "Sensor"] {
            assert!(!is_generic_input(n), "{n}");
        }
        assert_eq!(side_of_name("L Spare"), Some(Side::Left));
        assert_eq!(side_of_name("Pin 3"), None);
        assert_eq!(side_of_name("R_TA"), Some(Side::Right));
    }

    #[test]
    fn model_muscles_and_others() {
        assert_eq!(Gastrocnemius.model_muscle(), Some("GAS"));
        assert_eq!(MedialHamstrings.model_muscle(), Some("SM"));
        assert_eq!(BicepsFemoris.model_muscle(), Some("BFSH"));
        assert_eq!(Vasti.model_muscle(), Some("VAS"));
        for m in [GluteusMedius, Adductors, Peroneus, TibialisPosterior] {
            assert_eq!(m.model_muscle(), None, "{m:?}");
        }
        assert_eq!(GluteusMedius.region(), Region::Hip);
        assert_eq!(Peroneus.region(), Region::Ankle);
        assert_eq!(MedialHamstrings.region(), Region::Knee);
        // The model muscle names of the limb models all read back.
        for name in ["GMAX", "IL", "BFSH", "VAS", "SM", "RF", "SOL", "TA", "GAS", "Da", "Dp", "Br", "Tla", "Blo", "Tlo"]
        {
            assert_eq!(p(name).and_then(|(_, m)| m.model_muscle()), Some(name), "{name}");
        }
    }

    #[test]
    fn map_with_overrides() {
        let map = ChannelMap::builtin();
        let m = map.map("SOL").unwrap();
        assert_eq!((m.side, m.side_from, m.muscle), (Side::Right, SideSource::Assumed, Soleus));
        let m = map.map("L Tib Ant").unwrap();
        assert_eq!((m.side, m.side_from, m.configured), (Side::Left, SideSource::Name, false));
        assert_eq!(map.map("Pin 3"), None);

        let map = ChannelMap::with_overrides(&[
            "Pin 3=left/Tib Ant".into(),
            " X = VAS ".into(),
            "L_PE=GMED".into(),
            "EMG 4=L_gluteus_medius".into(),
            "SOL=left/GAS".into(),
        ])
        .unwrap();
        let m = map.map("Pin 3").unwrap();
        assert_eq!(
            (m.side, m.side_from, m.muscle, m.configured),
            (Side::Left, SideSource::Configured, TibialisAnterior, true)
        );
        let m = map.map("X").unwrap();
        assert_eq!((m.side, m.side_from, m.muscle), (Side::Right, SideSource::Assumed, Vasti));
        let m = map.map("L_PE").unwrap();
        assert_eq!((m.side, m.side_from, m.muscle), (Side::Left, SideSource::Name, GluteusMedius));
        let m = map.map("EMG 4").unwrap();
        assert_eq!((m.side, m.muscle), (Side::Left, GluteusMedius));
        assert_eq!(map.map("SOL").unwrap().muscle, Gastrocnemius, "an override replaces the name");
        assert!(map.overrides("SOL") && !map.overrides("TA"));

        for (bad, what) in [
            ("nothing", "expected"),
            ("A=up/VAS", "side"),
            ("=VAS", "expected"),
            ("A=", "expected"),
            ("A=XYZ", "unknown muscle"),
        ] {
            let e = ChannelMap::with_overrides(&[bad.into()]).unwrap_err().to_string();
            assert!(e.contains(what) && e.contains(bad), "{bad}: {e}");
        }
    }
}

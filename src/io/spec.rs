//! The JSON input contract of `splajn eval` (see the README):
//!
//! ```json
//! { "curves": [ { "points": [[0, 0], [1, 2], [3, 1]], "kind": "catmull-rom", "samples_per_segment": 8 } ] }
//! ```
//!
//! [`CurveSpec`] mirrors one entry; [`CurveSpec::build`] turns it into a
//! [`Curve`] with errors that name the curve and the point.

use std::fmt;
use std::marker::PhantomData;

use serde::de::value::MapAccessDeserializer;
use serde::de::{MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::batch::{CurveSource, Spec};
use crate::cardinal::{CardinalEnds, End};
use crate::curve::Curve;
use crate::error::SplineError;
use crate::kochanek::{Tcb, TcbParams};
use crate::parametrization::Parametrization;
use crate::points::{Points, Vector};
use super::rows::PointRows;
use crate::sampling::Plan;
use crate::spline::Spline;
use crate::tangents::{EndCondition, GlobalEnds, Knots};

/// The whole input file.
// `remote = "Self"`: the derived code becomes inherent functions, and the
// trait impls (`strict_object!`) accept only a JSON object; derive alone
// also accepts the fields as an array, which the contract does not.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct Input {
    /// The curves, evaluated and written in this order.
    #[serde(deserialize_with = "curve_list")]
    pub curves: Vec<CurveSpec>,
}

/// The curves' list, grown with `try_reserve`: a file of millions of
/// curves needs one contiguous block for them (3·10⁶ curves, 1.8 GB), and
/// an allocation that fails is an error here, where `Vec`'s own growth
/// aborted the process (found by review, under `ulimit -v`).
fn curve_list<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<CurveSpec>, D::Error> {
    struct Curves;
    impl<'de> Visitor<'de> for Curves {
        type Value = Vec<CurveSpec>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a list of curves")
        }
        fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<CurveSpec>, A::Error> {
            let mut v: Vec<CurveSpec> = Vec::new();
            while let Some(c) = seq.next_element::<CurveSpec>()? {
                if v.len() == v.capacity() {
                    let more = v.len().max(16);
                    v.try_reserve(more).map_err(|_| {
                        let bytes = (v.len() + more).saturating_mul(std::mem::size_of::<CurveSpec>());
                        <A::Error as serde::de::Error>::custom(format!("the list of curves needs {bytes} bytes of memory for {} curves, which could not be allocated", v.len() + more))
                    })?;
                }
                v.push(c);
            }
            Ok(v)
        }
    }
    d.deserialize_seq(Curves)
}

/// The spline kinds of the contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// The global C² Hermite spline (docs/math.md#global-c2-spline).
    Hermite,
    /// The local Hermite spline (docs/math.md#local-hermite-spline).
    HermiteLocal,
    /// The cardinal spline (docs/math.md#cardinal-splines).
    Cardinal,
    /// Catmull–Rom: cardinal with tension 0.
    CatmullRom,
    /// Kochanek–Bartels (docs/math.md#kochanek-bartels-splines).
    KochanekBartels,
}

/// An end condition of the global spline (`END` in the contract).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndSpec {
    /// `h'' = 0` at the end.
    Natural,
    /// The end segment is a parabola.
    Quadratic,
    /// The third derivative is continuous at the first (last) inner point.
    NotAKnot,
    /// The tangent of the parabola through the three end points.
    Bessel,
    /// The end tangent.
    Clamped(Vec<f64>),
    /// The second derivative at the end.
    Second(Vec<f64>),
    /// The third derivative of the end segment.
    Third(Vec<f64>),
}

/// The ends of cardinal, Catmull–Rom and Kochanek–Bartels splines: a name
/// or `{"clamped": …}` for both ends, or `{"start": END, "end": END}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndsSpec {
    /// Free ends: the curve runs from the second point to the last but one.
    Open,
    /// The end points are repeated as phantoms.
    Duplicate,
    /// The end points' neighbours mirrored through them as phantoms.
    Reflected,
    /// Phantom points that make the second derivative vanish at the ends.
    Relaxed,
    /// Phantom points that give the Bessel end tangents.
    Bessel,
    /// Phantom points that give these end tangents.
    #[serde(deserialize_with = "clamped_ends")]
    Clamped {
        /// The tangent at the first point.
        start: Vec<f64>,
        /// The tangent at the last point.
        end: Vec<f64>,
    },
    /// `{"start": END, "end": END}`: a different end at each end.
    #[serde(untagged)]
    PerEnd {
        /// The first point's end.
        start: OneEndSpec,
        /// The last point's end.
        end: OneEndSpec,
    },
}

/// The names of [`EndsSpec`]'s forms for both ends at once, as serde reads
/// them from a string: `"clamped"` alone is serde's "unit variant, expected
/// newtype variant", which [`explained`] words.
#[derive(Deserialize)]
#[serde(rename_all = "kebab-case")]
enum BothEnds {
    Open,
    Duplicate,
    Reflected,
    Relaxed,
    Bessel,
    Clamped(serde::de::IgnoredAny),
}

/// Read from the document itself, not from a buffered `serde_json::Value`:
/// an error inside the per-end form lies in `ends.start` or `ends.end` and
/// at the value at fault (read from a `Value`, every one was placed at the
/// end of `"ends"` and named only `ends`, so that `"end": 3` did not say
/// which end).
impl<'de> Deserialize<'de> for EndsSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Ends;
        impl<'de> Visitor<'de> for Ends {
            type Value = EndsSpec;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(r#"a name ("open", "duplicate", "reflected", "relaxed", "bessel"), {"clamped": {"start": [x, y, …], "end": [x, y, …]}}, or per end {"start": END, "end": END}"#)
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<EndsSpec, E> {
                Ok(match BothEnds::deserialize(serde::de::value::StrDeserializer::<E>::new(v))? {
                    BothEnds::Open => EndsSpec::Open,
                    BothEnds::Duplicate => EndsSpec::Duplicate,
                    BothEnds::Reflected => EndsSpec::Reflected,
                    BothEnds::Relaxed => EndsSpec::Relaxed,
                    BothEnds::Bessel => EndsSpec::Bessel,
                    // (Not from a string: a bare "clamped" is an error above.)
                    BothEnds::Clamped(_) => return Err(E::custom("\"clamped\" takes its tangents")),
                })
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<EndsSpec, A::Error> {
                use serde::de::Error;
                let Some(first) = map.next_key::<String>()? else {
                    return Err(A::Error::custom(r#"{} names no ends: give {"clamped": {"start": …, "end": …}} or {"start": END, "end": END}"#));
                };
                if first == "clamped" {
                    struct Both((Vec<f64>, Vec<f64>));
                    impl<'de> Deserialize<'de> for Both {
                        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                            clamped_ends(d).map(Both)
                        }
                    }
                    let Both((start, end)) = map.next_value()?;
                    return match map.next_key::<String>()? {
                        None => Ok(EndsSpec::Clamped { start, end }),
                        Some(k) if k == "clamped" => Err(A::Error::custom("duplicate field `clamped`")),
                        Some(k) => Err(A::Error::custom(format!("{k:?} beside \"clamped\": {{\"clamped\": …}} is an object of one key"))),
                    };
                }
                if first != "start" && first != "end" {
                    // serde's own words for a name it does not know (the
                    // names are `BothEnds`'s); a name it knows is a string,
                    // not a key.
                    return Err(match BothEnds::deserialize(serde::de::value::StrDeserializer::<A::Error>::new(&first)) {
                        Err(e) => A::Error::custom(format!("{e}, or per end \"start\" and \"end\"")),
                        Ok(_) => A::Error::custom(format!("{first:?} is a name for both ends, given as a string (\"ends\": {first:?}), not as a key")),
                    });
                }
                let (mut start, mut end) = (None, None);
                let mut key = Some(first);
                while let Some(k) = key {
                    let (slot, name) = match k.as_str() {
                        "start" => (&mut start, "start"),
                        "end" => (&mut end, "end"),
                        other => return Err(A::Error::custom(format!("per-end \"ends\": unknown field `{other}`, expected `start` or `end`"))),
                    };
                    if slot.is_some() {
                        return Err(A::Error::custom(format!("per-end \"ends\": duplicate field `{name}`")));
                    }
                    *slot = Some(map.next_value::<OneEndSpec>()?);
                    key = map.next_key()?;
                }
                match (start, end) {
                    (Some(start), Some(end)) => Ok(EndsSpec::PerEnd { start, end }),
                    (None, _) => Err(A::Error::custom("per-end \"ends\": missing field `start`")),
                    (_, None) => Err(A::Error::custom("per-end \"ends\": missing field `end`")),
                }
            }
        }
        d.deserialize_any(Ends)
    }
}

/// A JSON value as `serde_json::Value` reads it, but a key given twice in
/// one of its objects is an error, "duplicate field", as the derived
/// structs say: `Value` kept the last, so `"ends": {"start": "open",
/// "start": "bessel", …}`, `{"clamped": {"start": …, "end": A, "end": B}}`
/// and `{"alpha": 0.5, "alpha": 1}` were read without a word.
fn unique_value<'de, D: Deserializer<'de>>(d: D) -> Result<serde_json::Value, D::Error> {
    struct Unique(serde_json::Value);
    impl<'de> Deserialize<'de> for Unique {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            d.deserialize_any(UniqueVisitor).map(Unique)
        }
    }
    struct UniqueVisitor;
    impl<'de> Visitor<'de> for UniqueVisitor {
        type Value = serde_json::Value;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a JSON value")
        }
        fn visit_bool<E>(self, v: bool) -> Result<Self::Value, E> {
            Ok(v.into())
        }
        fn visit_i64<E>(self, v: i64) -> Result<Self::Value, E> {
            Ok(v.into())
        }
        fn visit_u64<E>(self, v: u64) -> Result<Self::Value, E> {
            Ok(v.into())
        }
        fn visit_f64<E>(self, v: f64) -> Result<Self::Value, E> {
            Ok(v.into())
        }
        fn visit_str<E>(self, v: &str) -> Result<Self::Value, E> {
            Ok(v.into())
        }
        fn visit_unit<E>(self) -> Result<Self::Value, E> {
            Ok(serde_json::Value::Null)
        }
        fn visit_none<E>(self) -> Result<Self::Value, E> {
            Ok(serde_json::Value::Null)
        }
        fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
            unique_value(d)
        }
        fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
            let mut v = Vec::new();
            while let Some(Unique(x)) = seq.next_element()? {
                v.push(x);
            }
            Ok(v.into())
        }
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
            use serde::de::Error;
            let mut m = serde_json::Map::new();
            while let Some(key) = map.next_key::<String>()? {
                if m.contains_key(&key) {
                    return Err(A::Error::custom(format!("duplicate field `{key}`")));
                }
                let Unique(x) = map.next_value()?;
                m.insert(key, x);
            }
            Ok(m.into())
        }
    }
    d.deserialize_any(UniqueVisitor)
}

/// One end of `{"start": END, "end": END}`.
// `remote = "Self"`: the derived code is inherent, read from the value that
// `unique_value` buffers (a key given twice is an error).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", rename_all = "kebab-case")]
pub enum OneEndSpec {
    /// Free: the end segment is dropped.
    Open,
    /// The end point repeated.
    Duplicate,
    /// The neighbour mirrored through the end point.
    Reflected,
    /// The second derivative vanishes at the end.
    Relaxed,
    /// The tangent of the parabola through the three end points.
    Bessel,
    /// The end tangent.
    Clamped(Vec<f64>),
}

impl<'de> Deserialize<'de> for OneEndSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let v = unique_value(d)?;
        // (An array by its kind: it may be long.)
        let given = match &v {
            serde_json::Value::String(_) | serde_json::Value::Object(_) => None,
            serde_json::Value::Array(_) => Some("an array".to_string()),
            other => Some(other.to_string()),
        };
        if let Some(given) = given {
            return Err(D::Error::custom(format!(r#"{given} is not an end: one of "open", "duplicate", "reflected", "relaxed", "bessel", or {{"clamped": [x, y, …]}}"#)));
        }
        OneEndSpec::deserialize(v).map_err(D::Error::custom)
    }
}

impl Serialize for OneEndSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        OneEndSpec::serialize(self, s)
    }
}

impl OneEndSpec {
    fn to_end(&self, which: &str) -> Result<End, SplineError> {
        Ok(match self {
            OneEndSpec::Open => End::Open,
            OneEndSpec::Duplicate => End::Duplicate,
            OneEndSpec::Reflected => End::Reflected,
            OneEndSpec::Relaxed => End::Relaxed,
            OneEndSpec::Bessel => End::Bessel,
            OneEndSpec::Clamped(v) => End::Clamped(vector(v, &format!("ends.{which}: the clamped tangent"))?),
        })
    }
}

/// The knot spacing of cardinal and Catmull–Rom splines
/// (docs/math.md#non-uniform-parametrization).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ParametrizationSpec {
    /// `Δ = 1`.
    Uniform,
    /// `Δ_i = |V_{i+1} − V_i|`.
    Chordal,
    /// `Δ_i = |V_{i+1} − V_i|^½`.
    Centripetal,
    /// `Δ_i = |V_{i+1} − V_i|^alpha`, `0 ≤ alpha ≤ 1`.
    Alpha(f64),
}

/// Read from its JSON value, so that a mistake says what is accepted
/// (serde's derive answered `{"alpha": 0.5, "beta": 1}` with "expected value").
impl<'de> Deserialize<'de> for ParametrizationSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let expected = "\"uniform\", \"chordal\", \"centripetal\" or {\"alpha\": a}";
        let v = unique_value(d)?;
        match &v {
            serde_json::Value::String(name) => match name.as_str() {
                "uniform" => Ok(ParametrizationSpec::Uniform),
                "chordal" => Ok(ParametrizationSpec::Chordal),
                "centripetal" => Ok(ParametrizationSpec::Centripetal),
                other => Err(D::Error::custom(format!("unknown {other:?}, expected {expected}"))),
            },
            serde_json::Value::Object(o) if o.len() == 1 && o.contains_key("alpha") => match o["alpha"].as_f64() {
                Some(alpha) => Ok(ParametrizationSpec::Alpha(alpha)),
                None => Err(D::Error::custom(format!("\"alpha\" must be a number, not {}", o["alpha"]))),
            },
            other => Err(D::Error::custom(format!("{other} is not one of {expected}"))),
        }
    }
}

impl ParametrizationSpec {
    /// The math's parametrization.
    #[must_use]
    pub fn to_parametrization(&self) -> Parametrization {
        match self {
            ParametrizationSpec::Uniform => Parametrization::Uniform,
            ParametrizationSpec::Chordal => Parametrization::CHORDAL,
            ParametrizationSpec::Centripetal => Parametrization::CENTRIPETAL,
            ParametrizationSpec::Alpha(a) => Parametrization::Alpha(*a),
        }
    }
}

/// A curve's sampling plan (docs/math.md#sampling-plans): in JSON an
/// object with one of `per_segment`, `at`, `arc_length`, `spacing` or
/// `tolerance` (with `max_per_segment` beside it, optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SamplingFields", into = "SamplingFields")]
pub enum SamplingSpec {
    /// `n` samples per segment, uniform in `t` (as `samples_per_segment`).
    PerSegment(u32),
    /// At these values of the curve's parameter, in this order.
    At(Vec<f64>),
    /// `N ≥ 2` samples equally spaced along the curve, both ends included.
    ArcLength(u32),
    /// A sample every `d` along the curve from its start, and its end.
    Spacing(f64),
    /// Each segment's samples for a chord error of at most `eps`, at most
    /// `max_per_segment` ([`crate::adaptive::DEFAULT_MAX_PER_SEGMENT`] when absent).
    Tolerance {
        /// The chord-error tolerance.
        eps: f64,
        /// The cap on each segment's samples.
        max_per_segment: Option<u32>,
    },
}

/// [`SamplingSpec`] as its JSON object (an object only: derive alone also
/// took `"sampling": [2]` as `{"per_segment": 2}`, found by review).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[doc(hidden)]
pub struct SamplingFields {
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    per_segment: Option<u32>,
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    at: Option<Vec<f64>>,
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    arc_length: Option<u32>,
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    spacing: Option<f64>,
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    tolerance: Option<f64>,
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    max_per_segment: Option<u32>,
}

impl TryFrom<SamplingFields> for SamplingSpec {
    type Error = String;

    fn try_from(f: SamplingFields) -> Result<Self, String> {
        if f.max_per_segment.is_some() && f.tolerance.is_none() {
            return Err("\"max_per_segment\" caps a \"tolerance\" plan; give it beside \"tolerance\"".into());
        }
        let given = [f.per_segment.is_some(), f.at.is_some(), f.arc_length.is_some(), f.spacing.is_some(), f.tolerance.is_some()];
        if given.iter().filter(|&&g| g).count() != 1 {
            return Err("\"sampling\" needs exactly one of \"per_segment\", \"at\", \"arc_length\", \"spacing\", \"tolerance\"".into());
        }
        Ok(match f {
            SamplingFields { per_segment: Some(n), .. } => SamplingSpec::PerSegment(n),
            SamplingFields { at: Some(us), .. } => SamplingSpec::At(us),
            SamplingFields { arc_length: Some(n), .. } => SamplingSpec::ArcLength(n),
            SamplingFields { spacing: Some(d), .. } => SamplingSpec::Spacing(d),
            SamplingFields { tolerance: Some(eps), max_per_segment, .. } => SamplingSpec::Tolerance { eps, max_per_segment },
            _ => unreachable!("one field is given"),
        })
    }
}

impl From<SamplingSpec> for SamplingFields {
    fn from(s: SamplingSpec) -> Self {
        let none = SamplingFields::default();
        match s {
            SamplingSpec::PerSegment(n) => SamplingFields { per_segment: Some(n), ..none },
            SamplingSpec::At(us) => SamplingFields { at: Some(us), ..none },
            SamplingSpec::ArcLength(n) => SamplingFields { arc_length: Some(n), ..none },
            SamplingSpec::Spacing(d) => SamplingFields { spacing: Some(d), ..none },
            SamplingSpec::Tolerance { eps, max_per_segment } => SamplingFields { tolerance: Some(eps), max_per_segment, ..none },
        }
    }
}

impl SamplingSpec {
    /// The math's plan.
    pub fn to_plan(&self) -> Result<Plan, SplineError> {
        match self {
            SamplingSpec::PerSegment(n) => Plan::uniform(*n),
            SamplingSpec::At(us) => Plan::at(us.clone()),
            SamplingSpec::ArcLength(n) => Plan::arc_length(*n),
            SamplingSpec::Spacing(d) => Plan::spacing(*d),
            SamplingSpec::Tolerance { eps, max_per_segment } => Plan::tolerance(*eps, max_per_segment.unwrap_or(crate::adaptive::DEFAULT_MAX_PER_SEGMENT)),
        }
    }
}

/// The periodic conditions of the global spline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Periodic {
    /// `r'_k = r'_0`, the second derivative continuous across the seam.
    Cyclic,
    /// `r'_k = −r'_0`, the second derivative flips sign across the seam.
    Acyclic,
}

/// A shape parameter: one number for the curve or one per point.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum OneOrMany {
    /// The same value at every point.
    One(f64),
    /// One value per point.
    Many(Vec<f64>),
}

/// Read by a visitor, not serde's untagged derive, whose only message for
/// any mistake was "data did not match any variant of untagged enum
/// OneOrMany": this one says what it found and what it expected.
impl<'de> Deserialize<'de> for OneOrMany {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Numbers;
        impl<'de> Visitor<'de> for Numbers {
            type Value = OneOrMany;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number, or an array of numbers (one per point)")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<OneOrMany, E> {
                Ok(OneOrMany::One(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<OneOrMany, E> {
                Ok(OneOrMany::One(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<OneOrMany, E> {
                Ok(OneOrMany::One(v as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<OneOrMany, A::Error> {
                let mut v = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1 << 16));
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(OneOrMany::Many(v))
            }
        }
        d.deserialize_any(Numbers)
    }
}

/// One curve of the contract.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct CurveSpec {
    /// Rows of 2, 3 or 4 numbers, the same width within a curve.
    pub points: PointRows,
    /// The spline kind.
    pub kind: Kind,
    /// Samples per segment, at least 1 (or `sampling`).
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub samples_per_segment: Option<u32>,
    /// The sampling plan, instead of `samples_per_segment`.
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub sampling: Option<SamplingSpec>,
    /// Global spline: the start condition (default natural).
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub start: Option<EndSpec>,
    /// Global spline: the end condition (default natural).
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub end: Option<EndSpec>,
    /// Global spline: cyclic or acyclic instead of start/end.
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub periodic: Option<Periodic>,
    /// The curve returns to its first point.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub closed: bool,
    /// Local spline: the first tangent.
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub r0: Option<Vec<f64>>,
    /// Local spline: the second tangent.
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub r1: Option<Vec<f64>>,
    /// Cardinal and Kochanek–Bartels: tension (default 0).
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub tension: Option<OneOrMany>,
    /// Kochanek–Bartels: bias (default 0).
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub bias: Option<OneOrMany>,
    /// Kochanek–Bartels: continuity (default 0).
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub continuity: Option<OneOrMany>,
    /// Cardinal, Catmull–Rom and Kochanek–Bartels: the ends (default
    /// duplicate; reflected under a non-uniform parametrization).
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub ends: Option<EndsSpec>,
    /// Cardinal, Catmull–Rom and the global spline: the knot spacing
    /// (default uniform).
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub parametrization: Option<ParametrizationSpec>,
    /// Global spline: the knots, one per segment end, instead of a parametrization.
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub knots: Option<Vec<f64>>,
    /// Widths: one for the curve, or one per point (docs/formats.md#widths).
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub widths: Option<OneOrMany>,
    /// Every kind: the first normal of the curve's frames (`--frames`),
    /// one number per component; made perpendicular to the first tangent.
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub normal: Option<Vec<f64>>,
}

/// What an optional field of the contract holds, for the error that
/// `null` in it gives ([`present`]).
trait Described {
    /// "a number", "a sampling plan".
    const WHAT: &'static str;
}
macro_rules! described {
    ($($t:ty => $what:literal),* $(,)?) => {
        $(impl Described for $t {
            const WHAT: &'static str = $what;
        })*
    };
}
described! {
    u32 => "an integer",
    f64 => "a number",
    Vec<f64> => "an array of numbers",
    OneOrMany => "a number or an array of numbers",
    SamplingSpec => "a sampling plan",
    EndSpec => "an end condition",
    EndsSpec => "a name of ends or an object of them",
    Periodic => "\"cyclic\" or \"acyclic\"",
    ParametrizationSpec => "a parametrization",
}

/// An optional field's value, present: `null` is an error, not the field
/// left out (which serde's `Option` took it for, so that `"tension": null`
/// was the default tension and, on a kind without a tension, no error).
fn present<'de, D: Deserializer<'de>, T: Deserialize<'de> + Described>(d: D) -> Result<Option<T>, D::Error> {
    struct Present<T>(PhantomData<T>);
    impl<'de, T: Deserialize<'de> + Described> Visitor<'de> for Present<T> {
        type Value = Option<T>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str(T::WHAT)
        }
        fn visit_none<E: serde::de::Error>(self) -> Result<Option<T>, E> {
            Err(E::custom(format!("null is not {}; leave the field out for its default", T::WHAT)))
        }
        fn visit_unit<E: serde::de::Error>(self) -> Result<Option<T>, E> {
            self.visit_none()
        }
        fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Option<T>, D::Error> {
            T::deserialize(d).map(Some)
        }
    }
    d.deserialize_option(Present(PhantomData))
}

/// A struct of the contract read from a JSON object's entries.
trait FromMap: Sized {
    /// What the object is, for "expected …" in messages.
    const WHAT: &'static str;
    fn from_map<'de, A: MapAccess<'de>>(map: A) -> Result<Self, A::Error>;
}

/// Deserializes `T` from a JSON object and nothing else (an array is an
/// invalid type; serde_json adds the line and column).
fn from_object<'de, D: Deserializer<'de>, T: FromMap>(d: D) -> Result<T, D::Error> {
    struct ObjectVisitor<T>(PhantomData<T>);
    impl<'de, T: FromMap> Visitor<'de> for ObjectVisitor<T> {
        type Value = T;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            write!(f, "{} as a JSON object", T::WHAT)
        }
        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
            T::from_map(map)
        }
    }
    d.deserialize_map(ObjectVisitor(PhantomData))
}

/// The trait impls of a `remote = "Self"` struct: Deserialize from an
/// object only, Serialize as derived.
macro_rules! strict_object {
    ($t:ident, $what:literal) => {
        impl FromMap for $t {
            const WHAT: &'static str = $what;
            fn from_map<'de, A: MapAccess<'de>>(map: A) -> Result<Self, A::Error> {
                // The inherent (derived) function, not the trait's: inherent
                // functions win path resolution.
                $t::deserialize(MapAccessDeserializer::new(map))
            }
        }
        impl<'de> Deserialize<'de> for $t {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                from_object(d)
            }
        }
        impl Serialize for $t {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                $t::serialize(self, s)
            }
        }
    };
}
strict_object!(Input, "the input");
strict_object!(CurveSpec, "a curve");
strict_object!(SamplingFields, "a sampling plan");

/// `{"clamped": {"start": [...], "end": [...]}}`: a struct variant, which
/// derive would also accept as `[start, end]`.
fn clamped_ends<'de, D: Deserializer<'de>>(d: D) -> Result<(Vec<f64>, Vec<f64>), D::Error> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Clamped {
        start: Vec<f64>,
        end: Vec<f64>,
    }
    impl FromMap for Clamped {
        const WHAT: &'static str = "clamped ends";
        fn from_map<'de, A: MapAccess<'de>>(map: A) -> Result<Self, A::Error> {
            <Clamped as Deserialize>::deserialize(MapAccessDeserializer::new(map))
        }
    }
    let c: Clamped = from_object(d)?;
    Ok((c.start, c.end))
}

/// A contract violation in one curve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    /// A field that does not apply to the curve's kind, or a conflict.
    #[error("curve {curve}: {message}")]
    Field {
        /// Index of the curve in the file.
        curve: usize,
        /// What is wrong.
        message: String,
    },
    /// The math refused the curve.
    #[error(transparent)]
    Spline(#[from] SplineError),
}

impl SpecError {
    /// What is wrong, without the curve's index: for a caller that names
    /// the curve itself (a batch), or where no one curve is at fault.
    #[must_use]
    pub fn reason(self) -> SplineError {
        match self {
            SpecError::Field { message, .. } => SplineError::InvalidSpec(message),
            SpecError::Spline(SplineError::Curve { source, .. }) => *source,
            SpecError::Spline(e) => e,
        }
    }
}

/// The vector of field `what` (named in the error: a length that no
/// curve has is the field's fault, not the points').
fn vector(v: &[f64], what: &str) -> Result<Vector, SplineError> {
    if !(2..=4).contains(&v.len()) {
        let numbers = if v.len() == 1 { "number" } else { "numbers" };
        return Err(SplineError::InvalidSpec(format!("{what} has {} {numbers}; it takes one per coordinate of the points (2, 3 or 4)", v.len())));
    }
    Vector::from_slice(v)
}

impl EndSpec {
    fn to_condition(&self) -> Result<EndCondition, SplineError> {
        Ok(match self {
            EndSpec::Natural => EndCondition::Natural,
            EndSpec::Quadratic => EndCondition::Quadratic,
            EndSpec::NotAKnot => EndCondition::NotAKnot,
            EndSpec::Bessel => EndCondition::Bessel,
            EndSpec::Clamped(v) => EndCondition::Clamped(vector(v, "a clamped end's tangent")?),
            EndSpec::Second(v) => EndCondition::Second(vector(v, "a second-derivative end's value")?),
            EndSpec::Third(v) => EndCondition::Third(vector(v, "a third-derivative end's value")?),
        })
    }
}

impl EndsSpec {
    /// The ends of the math, closed taking precedence.
    pub fn to_ends(&self, closed: bool) -> Result<CardinalEnds, SplineError> {
        if closed {
            return Ok(CardinalEnds::Closed);
        }
        Ok(match self {
            EndsSpec::Open => CardinalEnds::Open,
            EndsSpec::Duplicate => CardinalEnds::Duplicate,
            EndsSpec::Reflected => CardinalEnds::Reflected,
            EndsSpec::Relaxed => CardinalEnds::Relaxed,
            EndsSpec::Bessel => CardinalEnds::Bessel,
            EndsSpec::Clamped { start, end } => CardinalEnds::Clamped { start: vector(start, "the clamped start's tangent")?, end: vector(end, "the clamped end's tangent")? },
            EndsSpec::PerEnd { start, end } => CardinalEnds::PerEnd { start: start.to_end("start")?, end: end.to_end("end")? },
        })
    }
}

impl OneOrMany {
    fn at(&self, i: usize) -> f64 {
        match self {
            OneOrMany::One(x) => *x,
            OneOrMany::Many(v) => v[i],
        }
    }
    fn len(&self) -> Option<usize> {
        match self {
            OneOrMany::One(_) => None,
            OneOrMany::Many(v) => Some(v.len()),
        }
    }
}

impl CurveSpec {
    /// A curve of no points, in the place of one that did not parse
    /// ([`parse_each`]).
    #[must_use]
    pub fn stand_in() -> Self {
        serde_json::from_str(r#"{"kind": "catmull-rom", "points": [], "samples_per_segment": 1}"#).expect("a valid curve")
    }

    /// The sampling plan: `sampling`, else `samples_per_segment`.
    pub fn sampling(&self, index: usize) -> Result<Plan, SpecError> {
        let field = |message: &str| SpecError::Field { curve: index, message: message.into() };
        let plan = match (&self.sampling, self.samples_per_segment) {
            (Some(_), Some(_)) => return Err(field("\"sampling\" and \"samples_per_segment\" exclude each other")),
            (Some(s), None) => s.to_plan(),
            (None, Some(n)) => Plan::uniform(n),
            (None, None) => return Err(field("needs \"samples_per_segment\" or \"sampling\"")),
        };
        plan.map_err(|e| SpecError::Spline(e.in_curve(index)))
    }

    /// Builds curve number `index` (used in messages).
    pub fn build(&self, index: usize) -> Result<Curve, SpecError> {
        let spec = self.spec(index)?;
        let points = self.points.points().map_err(|e| SpecError::Spline(e.in_curve(index)))?;
        spec.spline.build(&points).map_err(|e| SpecError::Spline(e.in_curve(index)))
    }

    /// The construction and sampling of curve number `index`, with every
    /// field checked against its kind and its point count.
    pub fn spec(&self, index: usize) -> Result<Spec, SpecError> {
        let field = |message: String| SpecError::Field { curve: index, message };
        let wrap = |e: SplineError| SpecError::Spline(e.in_curve(index));
        let sampling = self.sampling(index)?;
        let global = matches!(self.kind, Kind::Hermite);
        let shaped = matches!(self.kind, Kind::Cardinal | Kind::CatmullRom | Kind::KochanekBartels);
        let misplaced = [
            ("start", self.start.is_some() && !global),
            ("end", self.end.is_some() && !global),
            ("periodic", self.periodic.is_some() && !global),
            ("r0", self.r0.is_some() && self.kind != Kind::HermiteLocal),
            ("r1", self.r1.is_some() && self.kind != Kind::HermiteLocal),
            ("ends", self.ends.is_some() && !shaped),
            ("tension", self.tension.is_some() && !matches!(self.kind, Kind::Cardinal | Kind::KochanekBartels)),
            ("bias", self.bias.is_some() && self.kind != Kind::KochanekBartels),
            ("continuity", self.continuity.is_some() && self.kind != Kind::KochanekBartels),
            ("closed", self.closed && self.kind == Kind::HermiteLocal),
            ("parametrization", self.parametrization.is_some() && !shaped && !global),
            ("knots", self.knots.is_some() && !global),
        ];
        if self.kind == Kind::KochanekBartels && self.parametrization.as_ref().is_some_and(|p| !p.to_parametrization().is_uniform()) {
            // No standard non-uniform form of the TCB tangents to follow.
            return Err(field("kochanek-bartels has no standard non-uniform form, so \"parametrization\" must be uniform; centripetal or chordal spacing is for hermite, catmull-rom and cardinal".into()));
        }
        if let Some((name, _)) = misplaced.iter().find(|(_, bad)| *bad) {
            return Err(field(format!("\"{name}\" does not apply to kind {:?}", kind_name(self.kind))));
        }
        let n = self.points.len();
        for (name, p) in [("tension", &self.tension), ("bias", &self.bias), ("continuity", &self.continuity)] {
            if let Some(len) = p.as_ref().and_then(OneOrMany::len) {
                if len != n {
                    return Err(field(format!("\"{name}\" has {len} values for {n} points")));
                }
            }
        }
        let parametrization = self.parametrization.as_ref().map_or(Parametrization::Uniform, ParametrizationSpec::to_parametrization);
        let default_ends = if parametrization.is_uniform() { EndsSpec::Duplicate } else { EndsSpec::Reflected };
        if self.closed && self.ends.is_some() {
            return Err(field("\"ends\" does not apply to closed curves, which have none".into()));
        }
        let ends = || self.ends.clone().unwrap_or(default_ends.clone()).to_ends(self.closed);
        let spline = match self.kind {
            Kind::Hermite => {
                let ends = self.global_ends(index)?;
                match (&self.knots, parametrization) {
                    (Some(_), _) if self.parametrization.is_some() => return Err(field("\"knots\" and \"parametrization\" exclude each other".into())),
                    (Some(k), _) => Spline::GlobalKnots { ends, knots: Knots::Values(k.clone()) },
                    (None, p) if !p.is_uniform() => Spline::GlobalKnots { ends, knots: Knots::Spacing(p) },
                    (None, _) => Spline::Global(ends),
                }
            }
            Kind::HermiteLocal => {
                let (Some(r0), Some(r1)) = (&self.r0, &self.r1) else {
                    return Err(field("kind \"hermite-local\" needs \"r0\" and \"r1\"".into()));
                };
                Spline::Local { r0: vector(r0, "\"r0\"").map_err(wrap)?, r1: vector(r1, "\"r1\"").map_err(wrap)? }
            }
            Kind::Cardinal => {
                let tension = match &self.tension {
                    None => 0.0,
                    Some(OneOrMany::One(t)) => *t,
                    Some(OneOrMany::Many(_)) => return Err(field("a cardinal spline takes one \"tension\" (per-point values are for kochanek-bartels)".into())),
                };
                Spline::Cardinal { tension, ends: ends().map_err(wrap)?, parametrization }
            }
            Kind::CatmullRom => Spline::Cardinal { tension: 0.0, ends: ends().map_err(wrap)?, parametrization },
            Kind::KochanekBartels => {
                let zero = OneOrMany::One(0.0);
                let (t, b, c) = (
                    self.tension.as_ref().unwrap_or(&zero),
                    self.bias.as_ref().unwrap_or(&zero),
                    self.continuity.as_ref().unwrap_or(&zero),
                );
                let params = if t.len().or(b.len()).or(c.len()).is_none() {
                    TcbParams::Uniform(Tcb::new(t.at(0), b.at(0), c.at(0)))
                } else {
                    TcbParams::PerPoint((0..n).map(|i| Tcb::new(t.at(i), b.at(i), c.at(i))).collect())
                };
                Spline::KochanekBartels { params, ends: ends().map_err(wrap)? }
            }
        };
        let normal = match &self.normal {
            None => None,
            Some(v) => {
                let n = vector(v, "\"normal\"").map_err(wrap)?;
                let dim = self.points.width();
                if n.dim != dim {
                    return Err(field(format!("\"normal\" has {} components, but the curve has {dim}", n.dim)));
                }
                Some(n.value.truncate())
            }
        };
        let spec = Spec { spline, sampling, normal };
        // The library's rule (a zero normal), named by the field.
        spec.unit_normal().map_err(|e| field(format!("\"normal\": {e}")))?;
        Ok(spec)
    }

    /// The global spline's ends: start/end conditions, periodic or closed.
    fn global_ends(&self, index: usize) -> Result<GlobalEnds, SpecError> {
        let field = |message: String| SpecError::Field { curve: index, message };
        let wrap = |e: SplineError| SpecError::Spline(e.in_curve(index));
        Ok(match (self.periodic, self.closed) {
            (Some(_), true) => return Err(field("\"closed\" and \"periodic\" exclude each other".into())),
            (Some(_), false) | (None, true) if self.start.is_some() || self.end.is_some() => {
                return Err(field("\"start\"/\"end\" do not apply to periodic or closed curves".into()))
            }
            (Some(Periodic::Cyclic), false) => GlobalEnds::Cyclic,
            (Some(Periodic::Acyclic), false) => GlobalEnds::Acyclic,
            (None, true) => GlobalEnds::Closed,
            (None, false) => GlobalEnds::Ends {
                start: self.start.as_ref().map_or(Ok(EndCondition::Natural), EndSpec::to_condition).map_err(wrap)?,
                end: self.end.as_ref().map_or(Ok(EndCondition::Natural), EndSpec::to_condition).map_err(wrap)?,
            },
        })
    }

    /// The input point index that the curve passes at `u = 0` (1 for open
    /// ends, which skip the first point), and whether indices wrap around.
    #[must_use]
    pub fn point_offset(&self) -> (usize, bool) {
        let open = matches!(self.ends, Some(EndsSpec::Open | EndsSpec::PerEnd { start: OneEndSpec::Open, .. })) && !self.closed;
        let wraps = self.closed || self.periodic.is_some();
        (usize::from(open), wraps)
    }
}

impl Kind {
    /// Every kind, in the contract's order.
    pub const ALL: [Kind; 5] = [Kind::Hermite, Kind::HermiteLocal, Kind::Cardinal, Kind::CatmullRom, Kind::KochanekBartels];
}

/// The contract's name of a kind.
#[must_use]
pub fn kind_name(k: Kind) -> &'static str {
    match k {
        Kind::Hermite => "hermite",
        Kind::HermiteLocal => "hermite-local",
        Kind::Cardinal => "cardinal",
        Kind::CatmullRom => "catmull-rom",
        Kind::KochanekBartels => "kochanek-bartels",
    }
}

/// The curves of a parsed input as a batch source: the specs are checked
/// up front (errors name the curve), the points when each curve is built.
pub struct SpecCurves<'a> {
    curves: &'a [CurveSpec],
    specs: Vec<Spec>,
    /// Why each curve that [`Self::keep_going`] found invalid is (its
    /// spec a stand-in); empty from [`Self::new`].
    invalid: Vec<Option<SplineError>>,
}

impl<'a> SpecCurves<'a> {
    /// Checks every curve's fields; fails on the first invalid one.
    pub fn new(curves: &'a [CurveSpec]) -> Result<Self, SpecError> {
        Self::checking(curves, 0..curves.len())
    }

    /// Checks the fields of curves `range` alone (those a run reads, such
    /// as a shard's), failing on the first invalid one; every other curve
    /// gets a stand-in spec, which nothing may read (so that an error in
    /// one curve does not fail the shards that leave it out).
    pub fn checking(curves: &'a [CurveSpec], range: std::ops::Range<usize>) -> Result<Self, SpecError> {
        let mut specs = Self::room(curves.len())?;
        for (i, c) in curves.iter().enumerate() {
            specs.push(if range.contains(&i) { c.spec(i)? } else { Self::stand_in() });
        }
        Ok(SpecCurves { curves, specs, invalid: Vec::new() })
    }

    /// Room for `n` specs, or an error (a million curves' specs take about
    /// 200 MB in one block, and failing to get it aborted, found by review).
    fn room<T>(n: usize) -> Result<Vec<T>, SpecError> {
        let mut v = Vec::new();
        crate::error::reserve(&mut v, n, "the list of the curves' specs")?;
        Ok(v)
    }

    /// The spec of a curve that is not read.
    fn stand_in() -> Spec {
        Spec { spline: crate::Spline::CATMULL_ROM, sampling: crate::Plan::PerSegment(crate::Sampling::ONE), normal: None }
    }

    /// Checks every curve's fields, and its widths (see
    /// [`super::widths::check`]), keeping each invalid curve as
    /// [`CurveSource::invalid`], for [`crate::batch::Batch::keep_going`] to
    /// leave out.
    pub fn keep_going(curves: &'a [CurveSpec]) -> Result<Self, SpecError> {
        Self::keep_going_after(curves, &[])
    }

    /// [`Self::keep_going`] of curves read by [`parse_each`]: `unparsed`
    /// holds, in the place of each curve that did not parse, its error
    /// (and `curves` a [`CurveSpec::stand_in`] there).
    pub fn keep_going_after(curves: &'a [CurveSpec], unparsed: &[Option<String>]) -> Result<Self, SpecError> {
        let any_widths = curves.iter().zip(unparsed.iter().map(Some).chain(std::iter::repeat(None))).any(|(c, u)| c.widths.is_some() && u.is_none_or(Option::is_none));
        let (mut specs, mut invalid) = (Self::room(curves.len())?, Self::room(curves.len())?);
        for (i, c) in curves.iter().enumerate() {
            if let Some(Some(message)) = unparsed.get(i) {
                specs.push(Self::stand_in());
                invalid.push(Some(SplineError::InvalidSpec(message.clone())));
                continue;
            }
            let checked = c.spec(i).and_then(|s| super::widths::check(c, any_widths).map(|()| s).map_err(|message| SpecError::Field { curve: i, message }));
            match checked {
                Ok(s) => {
                    specs.push(s);
                    invalid.push(None);
                }
                Err(e) => {
                    specs.push(Self::stand_in());
                    // The batch names the curve.
                    invalid.push(Some(e.reason()));
                }
            }
        }
        Ok(SpecCurves { curves, specs, invalid })
    }
}

impl CurveSource for SpecCurves<'_> {
    fn len(&self) -> usize {
        self.curves.len()
    }
    fn dim(&self, i: usize) -> usize {
        self.curves[i].points.width()
    }
    fn point_count(&self, i: usize) -> usize {
        self.curves[i].points.len()
    }
    fn points(&self, i: usize, points: &mut Points) -> Result<(), SplineError> {
        self.curves[i].points.to_points(points)
    }
    fn spec(&self, i: usize) -> &Spec {
        &self.specs[i]
    }
    fn invalid(&self, i: usize) -> Option<SplineError> {
        self.invalid.get(i).cloned().flatten()
    }
}

/// Parses the contract; serde's message carries the line and column.
/// Every struct of the contract must be a JSON object.
pub fn parse(text: &str) -> Result<Input, ParseError> {
    serde_json::from_str(text).map_err(|source| {
        // Only on error, parsed again to find where: a tracked path costs
        // every value of a valid input time.
        let mut de = serde_json::Deserializer::from_str(text);
        let (curve, field) = serde_path_to_error::deserialize::<_, Input>(&mut de).err().map_or((None, None), |e| {
            let mut segments = e.path().iter();
            match (segments.next(), segments.next()) {
                (Some(serde_path_to_error::Segment::Map { key }), Some(serde_path_to_error::Segment::Seq { index })) if key == "curves" => (Some(*index), field_of(segments)),
                _ => (None, None),
            }
        });
        ParseError { curve, field, source }
    })
}

/// The field a curve's parse error lies in, as `start` or `points[3][1]`
/// (`None` for the curve itself: an unknown field, a missing one).
fn field_of<'a>(rest: impl Iterator<Item = &'a serde_path_to_error::Segment>) -> Option<String> {
    let mut out = String::new();
    for segment in rest {
        match segment {
            serde_path_to_error::Segment::Map { key } if out.is_empty() => out.push_str(key),
            serde_path_to_error::Segment::Map { key } => {
                out.push('.');
                out.push_str(key);
            }
            serde_path_to_error::Segment::Seq { index } => out.push_str(&format!("[{index}]")),
            // Enum variants and unknown segments add nothing a user wrote.
            _ => {}
        }
    }
    (!out.is_empty()).then_some(out)
}

/// serde's message after the field it lies in (but an unknown field,
/// which it names), in [`explained`] words.
fn plain_message(message: &str, field: Option<&str>) -> String {
    let at = match field {
        Some(f) if !message.starts_with("unknown field") => format!("{f}: "),
        _ => String::new(),
    };
    format!("{at}{}", explained(message, field))
}

/// serde's message about `field`, with what a unit variant given for a
/// variant with a value means in the contract (`"start": "clamped"`).
pub fn explained(message: &str, field: Option<&str>) -> String {
    const BARE: &str = "invalid type: unit variant, expected newtype variant";
    // serde says only "expected value" of a number or null for a kind.
    if field == Some("kind") && message.starts_with("expected value") {
        let names: Vec<String> = Kind::ALL.iter().map(|&k| format!("\"{}\"", kind_name(k))).collect();
        let (last, rest) = names.split_last().expect("kinds");
        return format!("a kind is a string, one of {} and {last}{}", rest.join(", "), &message["expected value".len()..]);
    }
    // Nor of a global spline's end that is neither a name nor an object of
    // one key (`{}`, two conditions, a number).
    if matches!(field, Some("start" | "end")) && message.starts_with("expected value") {
        return format!(
            "an end condition is one of \"natural\", \"quadratic\", \"not-a-knot\" and \"bessel\", or an object of one key, {{\"clamped\": [x, y, …]}}, {{\"second\": [x, y, …]}} or {{\"third\": [x, y, …]}}{}",
            &message["expected value".len()..]
        );
    }
    let Some(i) = message.find(BARE) else { return message.to_string() };
    let example = match field {
        Some("ends") => r#"{"clamped": {"start": [x, y, …], "end": [x, y, …]}}, or per end {"start": {"clamped": [x, y, …]}, "end": "open"}"#,
        Some("ends.start" | "ends.end") => r#"{"clamped": [x, y, …]}"#,
        _ => r#"{"clamped": [x, y, …]} (or "second" or "third", each with its vector)"#,
    };
    // A per-end form's own prefix ("per-end \"ends\": ") says nothing more.
    let before = message[..i].trim_start_matches("per-end \"ends\": ");
    format!("{before}this option takes a value, as {example}, not a bare name{}", &message[i + BARE.len()..])
}

/// The contract read curve by curve, for `--keep-going`: a curve that
/// does not parse (an unknown field or kind, a value of the wrong type)
/// is an error in its place, `Err(message)` with its line and column in
/// `text`, and the other curves are read. A document that is not JSON, or
/// whose top level is wrong, fails whole, as with [`parse`].
pub fn parse_each(text: &str) -> Result<Vec<Result<CurveSpec, String>>, ParseError> {
    let inside = match parse(text) {
        Ok(input) => return Ok(input.curves.into_iter().map(Ok).collect()),
        // The error lies inside a curve: the curves are read one by one.
        Err(e) if e.curve.is_some() => e,
        Err(e) => return Err(e),
    };
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Raw<'a> {
        #[serde(borrow)]
        curves: Vec<&'a serde_json::value::RawValue>,
    }
    // Text that is not JSON (a NaN in a curve's points) cannot be cut
    // into curves: it stops the run, with the error `parse` placed in its
    // curve (found by review: without the curve and field). What is wrong
    // outside the curves (a field beside them) stops it too.
    let raw = match serde_json::from_str::<Raw<'_>>(text) {
        Ok(raw) => raw,
        // The whole parse's error where it is this one (an earlier curve's
        // wrong field would hide the text that stops the run).
        Err(source) if (source.is_syntax() || source.is_eof()) && (inside.source.is_syntax() || inside.source.is_eof()) => return Err(inside),
        Err(source) => return Err(ParseError { curve: None, field: None, source }),
    };
    Ok(raw
        .curves
        .iter()
        .map(|curve| {
            serde_path_to_error::deserialize::<_, CurveSpec>(&mut serde_json::Deserializer::from_str(curve.get())).map_err(|e| {
                let field = field_of(e.path().iter());
                let e = e.into_inner();
                // serde_json places the error in the curve's text: placed in the file's.
                let offset = curve.get().as_ptr() as usize - text.as_ptr() as usize;
                let before = &text[..offset];
                let line = before.matches('\n').count() + e.line();
                let column = if e.line() == 1 { before.len() - before.rfind('\n').map_or(0, |n| n + 1) + e.column() } else { e.column() };
                let message = e.to_string();
                let message = plain_message(message.strip_suffix(&format!(" at line {} column {}", e.line(), e.column())).unwrap_or(&message), field.as_deref());
                format!("{message} at line {line} column {column}")
            })
        })
        .collect())
}

/// A JSON input that does not parse: serde_json's error, which gives the
/// line and column, and the curve it lies in where it lies in one.
#[derive(Debug, thiserror::Error)]
#[error("{}{}", curve.map(|c| format!("curve {c}: ")).unwrap_or_default(), plain_message(&source.to_string(), field.as_deref()))]
pub struct ParseError {
    /// Index of the curve in the file's `"curves"`.
    pub curve: Option<usize>,
    /// The curve's field the error lies in (`start`, `points[3][1]`).
    pub field: Option<String>,
    /// What serde_json says, with the line and column.
    pub source: serde_json::Error,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A parse error inside a curve names it, beside serde_json's line and
    /// column; one outside the curves does not.
    /// `null` in an optional field was the field left out.
    #[test]
    fn null_is_not_an_absent_field() {
        let e = parse(r#"{"curves": [{"kind": "cardinal", "samples_per_segment": 2, "points": [[0, 0], [1, 1]], "tension": null}]}"#).unwrap_err();
        assert_eq!(e.to_string(), "curve 0: tension: null is not a number or an array of numbers; leave the field out for its default at line 1 column 103");
        let e = parse(r#"{"curves": [{"kind": "catmull-rom", "sampling": {"spacing": null}, "points": [[0, 0], [1, 1]]}]}"#).unwrap_err();
        assert!(e.to_string().starts_with("curve 0: sampling.spacing: null is not a number; leave the field out"), "{e}");
        // Left out, the defaults; given, the values.
        let c = parse(r#"{"curves": [{"kind": "cardinal", "samples_per_segment": 2, "points": [[0, 0], [1, 1]], "tension": 0.5}]}"#).unwrap().curves.remove(0);
        assert_eq!(c.tension, Some(OneOrMany::One(0.5)));
    }

    /// Per-end ends' errors lie in `ends.start` or `ends.end`.
    #[test]
    fn per_end_errors_name_the_end() {
        let e = parse(r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0], [1, 1]], "ends": {"start": "open", "end": 3}}]}"#).unwrap_err();
        assert_eq!((e.curve, e.field.as_deref()), (Some(0), Some("ends.end")), "{e}");
        let e = parse(r#"{"curves": [{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0], [1, 1]], "ends": {"start": {"clamped": [1, "a"]}, "end": "open"}}]}"#).unwrap_err();
        assert_eq!((e.curve, e.field.as_deref()), (Some(0), Some("ends.start")), "{e}");
        // The forms still read, and write back as they read.
        for ends in [r#""relaxed""#, r#"{"clamped":{"start":[1.0,0.0],"end":[0.0,1.0]}}"#, r#"{"start":"open","end":{"clamped":[1.0,-1.0]}}"#] {
            let text = format!(r#"{{"curves":[{{"points":[[0.0,0.0],[1.0,1.0]],"kind":"catmull-rom","samples_per_segment":2,"ends":{ends}}}]}}"#);
            assert_eq!(serde_json::to_string(&parse(&text).unwrap()).unwrap(), text);
        }
    }

    #[test]
    fn parse_errors_name_the_curve() {
        let good = r#"{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0], [1, 1]]}"#;
        for (bad, says) in [
            (r#"{"kind": "catmull-rom", "dim": 3, "samples_per_segment": 2, "points": [[0, 0], [1, 1]]}"#, "curve 2: unknown field `dim`"),
            (r#"{"kind": "catmull-rom", "samples_per_segment": "x", "points": [[0, 0], [1, 1]]}"#, "curve 2: samples_per_segment: invalid type: string \"x\", expected u32 at line 1"),
            (r#"{"kind": "catmull-rom", "samples_per_segment": 2, "points": [[0, 0], [1, "a"]]}"#, "curve 2: points[1][1]: invalid type: string \"a\""),
            (r#"{"kind": "cardinal", "tension": "x", "samples_per_segment": 2, "points": [[0, 0], [1, 1]]}"#, "curve 2: tension: invalid type: string \"x\", expected a number, or an array of numbers (one per point) at line 1"),
            (r#"{"kind": "cardinal", "tension": [0.5, true], "samples_per_segment": 2, "points": [[0, 0], [1, 1]]}"#, "curve 2: tension[1]: invalid type: boolean `true`, expected f64 at line 1"),
            (r#"{"kind": "cardinal", "parametrization": {"alpha": 0.5, "beta": 1}, "samples_per_segment": 2, "points": [[0, 0], [1, 1]]}"#, "curve 2: parametrization: {\"alpha\":0.5,\"beta\":1} is not one of \"uniform\", \"chordal\", \"centripetal\" or {\"alpha\": a}"),
            (r#"{"kind": "cardinal", "parametrization": "foo", "samples_per_segment": 2, "points": [[0, 0], [1, 1]]}"#, "curve 2: parametrization: unknown \"foo\", expected"),
            (r#"{"kind": "cardinal", "parametrization": {"alpha": "x"}, "samples_per_segment": 2, "points": [[0, 0], [1, 1]]}"#, "curve 2: parametrization: \"alpha\" must be a number, not \"x\""),
        ] {
            let e = parse(&format!("{{\"curves\": [{good}, {good}, {bad}]}}")).unwrap_err();
            assert_eq!(e.curve, Some(2));
            assert!(e.to_string().starts_with(says), "{e}");
        }
        for outside in [r#"{"curves": []} x"#, r#"{"curvez": []}"#, "["] {
            let e = parse(outside).unwrap_err();
            assert_eq!(e.curve, None, "{e}");
            assert_eq!(e.to_string(), e.source.to_string());
        }
    }

    fn one(json: &str) -> Result<Curve, SpecError> {
        let input = parse(&format!("{{\"curves\": [{json}]}}")).unwrap();
        input.curves[0].build(0)
    }

    #[test]
    fn spec_parses_every_end_form() {
        let c = one(r#"{"points": [[0,0],[1,1],[2,0]], "kind": "hermite", "samples_per_segment": 2,
                        "start": {"clamped": [1, 0]}, "end": "not-a-knot"}"#)
        .unwrap();
        assert_eq!(c.segment_count(), 2);
        let c = one(r#"{"points": [[0,0],[1,1],[2,0],[3,3]], "kind": "cardinal", "tension": 0.5, "samples_per_segment": 2,
                        "ends": {"clamped": {"start": [1, 0], "end": [0, 1]}}}"#)
        .unwrap();
        assert_eq!(c.segment_count(), 3);
        let c = one(r#"{"points": [[0,0],[1,1],[2,0]], "kind": "kochanek-bartels", "samples_per_segment": 2,
                        "bias": [0, 0.5, 1], "closed": true}"#)
        .unwrap();
        assert_eq!(c.segment_count(), 3);
    }

    #[test]
    fn spec_names_the_curve_and_point_of_bad_input() {
        let e = one(r#"{"points": [[0,0],[1,1,1]], "kind": "hermite", "samples_per_segment": 2}"#).unwrap_err();
        assert_eq!(e.to_string(), "curve 0: point 1 has 3 components, but the curve has 2");
        let e = one(r#"{"points": [[0,0]], "kind": "catmull-rom", "samples_per_segment": 2}"#).unwrap_err();
        assert!(e.to_string().contains("needs at least 2 points, but was given 1"), "{e}");
        let e = one(r#"{"points": [[0,0],[1,0]], "kind": "catmull-rom", "samples_per_segment": 0}"#).unwrap_err();
        assert!(e.to_string().contains("at least 1"), "{e}");
        let e = one(r#"{"points": [[0,0],[1,0],[2,1]], "kind": "cardinal", "tension": 1, "ends": "relaxed", "samples_per_segment": 2}"#).unwrap_err();
        assert!(e.to_string().contains("s = 0"), "{e}");
        let e = one(r#"{"points": [[0,0],[1,0]], "kind": "catmull-rom", "bias": 1, "samples_per_segment": 2}"#).unwrap_err();
        assert!(e.to_string().contains("\"bias\" does not apply"), "{e}");
        // A closed curve has no ends to give.
        let e = one(r#"{"points": [[0,0],[1,1],[2,0]], "kind": "catmull-rom", "closed": true, "ends": "open", "samples_per_segment": 1}"#).unwrap_err();
        assert!(e.to_string().contains("\"ends\" does not apply to closed curves"), "{e}");
        // A vector no curve could take names its field, not the points.
        let e = one(r#"{"points": [[0,0],[1,1]], "kind": "hermite", "start": {"clamped": [1]}, "samples_per_segment": 1}"#).unwrap_err();
        assert!(e.to_string().contains("a clamped end's tangent has 1 number;"), "{e}");
        let e = one(r#"{"points": [[0,0],[1,1]], "kind": "hermite-local", "r0": [1, 0, 0, 0, 0], "r1": [1, 0], "samples_per_segment": 1}"#).unwrap_err();
        assert!(e.to_string().contains("\"r0\" has 5 numbers"), "{e}");
    }

    #[test]
    fn spec_rejects_unknown_kinds_and_fields() {
        let e = parse(r#"{"curves": [{"points": [[0,0],[1,0]], "kind": "bezier", "samples_per_segment": 2}]}"#).unwrap_err();
        assert!(e.to_string().contains("unknown variant `bezier`"), "{e}");
        let e = parse(r#"{"curves": [{"points": [[0,0],[1,0]], "kind": "hermite", "samples": 2}]}"#).unwrap_err();
        assert!(e.to_string().contains("unknown field `samples`"), "{e}");
    }

    /// A kind that is not a string: serde said "expected value".
    #[test]
    fn a_kind_that_is_not_a_string_says_what_a_kind_is() {
        for kind in ["3", "null", "[1]"] {
            let e = parse(&format!(r#"{{"curves": [{{"kind": {kind}, "samples_per_segment": 2, "points": [[0, 0], [1, 1]]}}]}}"#)).unwrap_err();
            assert!(e.to_string().starts_with(r#"curve 0: kind: a kind is a string, one of "hermite", "#), "{kind}: {e}");
            assert!(e.to_string().contains(" at line 1 column "), "{kind}: {e}");
        }
        // The message lists every kind, each a name the contract takes.
        let e = parse(r#"{"curves": [{"kind": 3, "samples_per_segment": 2, "points": [[0, 0], [1, 1]]}]}"#).unwrap_err().to_string();
        for k in Kind::ALL {
            assert!(e.contains(&format!("\"{}\"", kind_name(k))), "{e}");
            assert_eq!(serde_json::from_str::<Kind>(&format!("\"{}\"", kind_name(k))).unwrap(), k);
        }
        assert!(e.contains(r#""catmull-rom" and "kochanek-bartels" at line"#), "{e}");
    }

    /// Text that is not JSON inside a curve stops `--keep-going`'s reading
    /// too, with the curve and field that `parse` names (it lost them).
    #[test]
    fn keep_going_names_the_curve_of_a_syntax_error() {
        let text = r#"{"curves": [{"kind": "hermite", "samples_per_segment": 2, "points": [[0, 0], [1, 1]]},
                      {"kind": "hermite", "samples_per_segment": 2, "points": [[0, 0], [NaN, 1]]}]}"#;
        let (whole, each) = (parse(text).unwrap_err(), parse_each(text).unwrap_err());
        assert_eq!(each.to_string(), whole.to_string());
        assert!(each.to_string().starts_with("curve 1: points[1][0]: expected value at line 2"), "{each}");
        // An earlier curve's wrong field, which --keep-going leaves out, does
        // not stand for the text that stops the run, nor for a cut file.
        let bogus = r#"{"kind": "hermite", "bogus": 1, "samples_per_segment": 2, "points": [[0, 0], [1, 1]]}"#;
        let text = format!(r#"{{"curves": [{bogus}, {{"kind": "hermite", "samples_per_segment": 2, "points": [[0, 0], [NaN, 1]]}}]}}"#);
        let e = parse_each(&text).unwrap_err().to_string();
        assert!(e.starts_with("expected value at line 1 column "), "{e}");
        let cut = format!(r#"{{"curves": [{bogus}, {{"kind": "hermite""#);
        let e = parse_each(&cut).unwrap_err().to_string();
        assert!(e.starts_with("EOF while parsing"), "{e}");
    }

    /// Regression (issue 10): serde derive accepts a struct written as the
    /// array of its fields; the contract's objects must be objects.
    #[test]
    fn spec_objects_given_as_arrays_are_errors() {
        let e = parse(r#"[[[[[0,0],[1,1]],"hermite",2]]]"#).unwrap_err();
        assert_eq!(e.to_string(), "invalid type: sequence, expected the input as a JSON object at line 1 column 0");
        let e = parse(r#"{"curves": [[[[0,0],[1,1]],"hermite",2]]}"#).unwrap_err();
        assert_eq!(e.to_string(), "curve 0: invalid type: sequence, expected a curve as a JSON object at line 1 column 12");
        let e = parse(r#"{"curves": [{"points": [[0,0],[1,1]], "kind": "cardinal", "samples_per_segment": 2,
                          "ends": {"clamped": [[1, 0], [0, 1]]}}]}"#)
        .unwrap_err();
        assert!(e.to_string().starts_with("curve 0: ends.clamped: invalid type: sequence, expected clamped ends as a JSON object at line 2"), "{e}");
        // `[2]` was `{"per_segment": 2}`, and `[null, null, null, null, 0.5]` a tolerance.
        for plan in ["[2]", "[null, null, null, null, 0.5]"] {
            let e = parse(&format!(r#"{{"curves": [{{"kind": "catmull-rom", "points": [[0,0],[1,2]], "sampling": {plan}}}]}}"#)).unwrap_err();
            assert!(e.to_string().starts_with("curve 0: sampling: invalid type: sequence, expected a sampling plan as a JSON object"), "{e}");
        }
        // Through the trait too, not only through `parse`.
        assert!(serde_json::from_str::<CurveSpec>(r#"[[[0,0],[1,1]],"hermite",2]"#).is_err());
        assert!(serde_json::from_value::<Input>(serde_json::json!([[]])).is_err());
        // Objects still work, and errors inside them keep their position.
        assert!(parse(r#"{"curves": []}"#).unwrap().curves.is_empty());
        let e = parse("{\"curves\": [{\"points\": [[0,0]],\n \"kind\": \"hermite\", \"samples_per_segment\": \"x\"}]}").unwrap_err();
        assert!(e.to_string().contains("expected u32 at line 2"), "{e}");
        // Neither plan: named when the curve is checked.
        let input = parse("{\"curves\": [{\"points\": [[0,0]], \"kind\": \"hermite\"}]}").unwrap();
        let e = input.curves[0].spec(0).unwrap_err();
        assert_eq!(e.to_string(), "curve 0: needs \"samples_per_segment\" or \"sampling\"");
        let e = parse(r#"{"curves": [], "extra": 1}"#).unwrap_err();
        assert!(e.to_string().contains("unknown field `extra`"), "{e}");
    }

    #[test]
    fn spec_round_trips_through_serialize() {
        let text = r#"{"curves":[{"points":[[0.0,0.0],[1.0,1.0]],"kind":"cardinal","samples_per_segment":2,"tension":0.5,"ends":{"clamped":{"start":[1.0,0.0],"end":[0.0,1.0]}}}]}"#;
        let input = parse(text).unwrap();
        assert_eq!(serde_json::to_string(&input).unwrap(), text);
    }

    /// `float_roundtrip`: numbers are read correctly rounded.
    #[test]
    fn spec_numbers_are_correctly_rounded() {
        // Without the feature serde_json reads these one ulp off.
        let input = parse(r#"{"curves": [{"points": [[1.947700395895162e-169, -1.490143767845386e129], [6.162599865641032e196, 1]], "kind": "hermite", "samples_per_segment": 1}]}"#).unwrap();
        let rows: Vec<&[f64]> = input.curves[0].points.rows().collect();
        assert_eq!(rows[0], &[1.947700395895162e-169, -1.490143767845386e129]);
        assert_eq!(rows[1][0], 6.162599865641032e196);
    }

    #[test]
    fn spec_kochanek_bartels_refuses_tension_above_one_like_cardinal() {
        for kind in ["cardinal", "kochanek-bartels"] {
            let e = one(&format!(r#"{{"points": [[0,0],[1,1],[2,0]], "kind": "{kind}", "tension": 1.5, "samples_per_segment": 2}}"#)).unwrap_err();
            assert_eq!(e.to_string(), "curve 0: tension 1.5 gives a negative scale s = -0.25; the tension must be at most 1");
        }
    }
}

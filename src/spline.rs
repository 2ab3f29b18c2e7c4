//! The spline kind of a curve apart from its points: which construction
//! turns the points into segments, with its shape parameters and ends. The
//! batch API takes one per curve, or one for all.

use crate::cardinal::{cardinal_segments, CardinalEnds};
use crate::curve::{check_segments, Curve};
use crate::error::Result;
use crate::kochanek::{kochanek_segments, TcbParams};
use crate::parametrization::Parametrization;
use crate::points::{Points, Vector};
use crate::segment::Segment;
use crate::tangents::global::global_segments;
use crate::tangents::local::{local_segments, LOCAL_GROWTH_LIMIT};
use crate::tangents::knots::{global_knot_segments, Knots};
use crate::tangents::GlobalEnds;

/// A construction of docs/math.md and its parameters.
#[derive(Debug, Clone, PartialEq)]
pub enum Spline {
    /// The global C² Hermite spline ([`Curve::global`]).
    Global(GlobalEnds),
    /// The global C² Hermite spline on non-uniform knots ([`Curve::global_on`]).
    GlobalKnots {
        /// The ends.
        ends: GlobalEnds,
        /// The knots, given or spaced by the points.
        knots: Knots,
    },
    /// The local Hermite spline ([`Curve::local`]) from its first two tangents.
    Local {
        /// `r'_0`.
        r0: Vector,
        /// `r'_1`.
        r1: Vector,
    },
    /// The cardinal spline of a tension ([`Curve::cardinal`]); tension 0 is Catmull–Rom.
    Cardinal {
        /// `T`, with scale `s = (1 − T)/2`.
        tension: f64,
        /// The ends.
        ends: CardinalEnds,
        /// The knot spacing (docs/math.md#non-uniform-parametrization).
        parametrization: Parametrization,
    },
    /// The Kochanek–Bartels spline ([`Curve::kochanek_bartels`]).
    KochanekBartels {
        /// One triple, or one per point.
        params: TcbParams,
        /// The ends.
        ends: CardinalEnds,
    },
}

/// Scratch space for building segments, kept across curves.
#[derive(Debug, Default)]
pub(crate) struct Workspace {
    pub tangents: Vec<glam::DVec4>,
}

impl Spline {
    /// Catmull–Rom with duplicated ends, the common choice for hair.
    pub const CATMULL_ROM: Spline = Spline::Cardinal { tension: 0.0, ends: CardinalEnds::Duplicate, parametrization: Parametrization::Uniform };

    /// Centripetal Catmull–Rom with reflected ends, three.js's default.
    pub const CENTRIPETAL_CATMULL_ROM: Spline = Spline::Cardinal { tension: 0.0, ends: CardinalEnds::Reflected, parametrization: Parametrization::CENTRIPETAL };

    /// The number of segments a curve of `points` points gets (0 where the
    /// construction needs more points; building such a curve fails).
    #[must_use]
    pub fn segment_count(&self, points: usize) -> usize {
        match self {
            Spline::Global(GlobalEnds::Closed) | Spline::GlobalKnots { ends: GlobalEnds::Closed, .. } => points,
            Spline::Global(_) | Spline::GlobalKnots { .. } | Spline::Local { .. } => points.saturating_sub(1),
            Spline::Cardinal { ends, .. } | Spline::KochanekBartels { ends, .. } => ends.segment_count(points),
        }
    }

    /// The curve through `points`.
    pub fn build(&self, points: &Points) -> Result<Curve> {
        let mut segments = Vec::with_capacity(self.segment_count(points.len()));
        self.segments_into(points, &mut Workspace::default(), &mut segments)?;
        check_segments(&segments)?;
        Ok(Curve::from_segments(points.dim(), segments))
    }

    /// Appends the segments of the curve through `points` to `out`,
    /// unchecked: the batch checks them as it builds the table rows
    /// (`TableBuilder::push_curve`), the per-curve API in [`Spline::build`].
    pub(crate) fn segments_into(&self, points: &Points, ws: &mut Workspace, out: &mut Vec<Segment>) -> Result<()> {
        match self {
            Spline::Global(ends) => global_segments(points, ends, &mut ws.tangents, out),
            Spline::GlobalKnots { ends, knots } => global_knot_segments(points, ends, knots, out),
            Spline::Local { r0, r1 } => local_segments(points, *r0, *r1, LOCAL_GROWTH_LIMIT, out),
            Spline::Cardinal { tension, ends, parametrization } => cardinal_segments(points, *tension, ends, *parametrization, out),
            Spline::KochanekBartels { params, ends } => kochanek_segments(points, params, ends, out),
        }
    }

    /// Whether the spline is [`Spline::CATMULL_ROM`] however it was asked
    /// for: a cardinal spline of tension 0, duplicated ends (given once or
    /// per end) and α = 0, or Kochanek–Bartels with `T = b = c = 0` at every
    /// point and duplicated ends. Each has Catmull–Rom's tangents
    /// `(V_{i+1} − V_{i−1}) / 2`, so the same curve: what USD's pinned
    /// Catmull–Rom draws from the points.
    #[must_use]
    pub fn is_catmull_rom(&self) -> bool {
        use crate::cardinal::End;
        let duplicated = |e: &CardinalEnds| matches!(e, CardinalEnds::Duplicate | CardinalEnds::PerEnd { start: End::Duplicate, end: End::Duplicate });
        let zero = |p: &crate::kochanek::Tcb| p.tension == 0.0 && p.bias == 0.0 && p.continuity == 0.0;
        match self {
            Spline::Cardinal { tension, ends, parametrization } => *tension == 0.0 && duplicated(ends) && parametrization.is_uniform(),
            Spline::KochanekBartels { params: TcbParams::Uniform(p), ends } => duplicated(ends) && zero(p),
            Spline::KochanekBartels { params: TcbParams::PerPoint(ps), ends } => duplicated(ends) && ps.iter().all(zero),
            _ => false,
        }
    }

    /// Whether the curve returns to its first point by construction (closed ends).
    #[must_use]
    pub fn is_closed(&self) -> bool {
        match self {
            Spline::Global(ends) | Spline::GlobalKnots { ends, .. } => *ends == GlobalEnds::Closed,
            Spline::Cardinal { ends, .. } | Spline::KochanekBartels { ends, .. } => *ends == CardinalEnds::Closed,
            Spline::Local { .. } => false,
        }
    }

    /// The first knot `u_0` of the curve's parameter: the first of given
    /// knots, else 0.
    #[must_use]
    pub fn knot_start(&self) -> f64 {
        match self {
            Spline::GlobalKnots { knots: Knots::Values(u), .. } => u.first().copied().unwrap_or(0.0),
            _ => 0.0,
        }
    }

    /// The knots themselves where they were given (`"knots"`): the sums
    /// of their spans may round off them, and a parameter on the last
    /// knot must still lie on the curve.
    #[must_use]
    pub fn knot_values(&self) -> Option<&[f64]> {
        match self {
            Spline::GlobalKnots { knots: Knots::Values(u), .. } => Some(u),
            _ => None,
        }
    }

    /// Whether every segment spans 1 in the curve's own parameter `u` by
    /// its construction (no given knots, no non-uniform parametrization):
    /// its derivatives in `t` are then those in `u`. False may still have
    /// spans of 1 (chords of length 1 under a chordal parametrization).
    #[must_use]
    pub fn has_unit_spans(&self) -> bool {
        match self {
            Spline::GlobalKnots { .. } => false,
            Spline::Cardinal { parametrization, .. } => parametrization.is_uniform(),
            _ => true,
        }
    }

    /// Appends each segment's span in the curve's own parameter `u`
    /// (`Δ_i = u_{i+1} − u_i`: 1 for uniform curves) to `out`: what turns
    /// a derivative in `t` into one in `u` (divide by it).
    pub(crate) fn spans_into(&self, points: &Points, out: &mut Vec<f64>) -> Result<()> {
        match self {
            Spline::GlobalKnots { ends, knots } => crate::tangents::knots::knot_spans(points, ends, knots, out),
            Spline::Cardinal { tension, ends, parametrization } if !parametrization.is_uniform() => crate::cardinal::spans(points, *tension, ends, *parametrization, out),
            _ => {
                out.extend(std::iter::repeat_n(1.0, self.segment_count(points.len())));
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kochanek::Tcb;
    use crate::tangents::EndCondition;

    /// Catmull–Rom however asked for is `is_catmull_rom`; a tension, other
    /// ends, a non-uniform parametrization or a shaped tangent are not.
    #[test]
    fn catmull_rom_is_recognised_in_each_of_its_forms() {
        use crate::cardinal::End;
        let per_end = |start, end| CardinalEnds::PerEnd { start, end };
        let cardinal = |tension, ends, parametrization| Spline::Cardinal { tension, ends, parametrization };
        let tcb = |t, b, c| Tcb { tension: t, bias: b, continuity: c };
        let kb = |params, ends| Spline::KochanekBartels { params, ends };
        for yes in [Spline::CATMULL_ROM, cardinal(-0.0, per_end(End::Duplicate, End::Duplicate), Parametrization::Uniform), kb(TcbParams::Uniform(tcb(0.0, 0.0, 0.0)), CardinalEnds::Duplicate), kb(TcbParams::PerPoint(vec![tcb(0.0, 0.0, 0.0); 3]), CardinalEnds::Duplicate)] {
            assert!(yes.is_catmull_rom(), "{yes:?}");
        }
        for no in [
            cardinal(0.5, CardinalEnds::Duplicate, Parametrization::Uniform),
            cardinal(0.0, CardinalEnds::Open, Parametrization::Uniform),
            cardinal(0.0, per_end(End::Duplicate, End::Reflected), Parametrization::Uniform),
            Spline::CENTRIPETAL_CATMULL_ROM,
            kb(TcbParams::Uniform(tcb(0.0, 0.5, 0.0)), CardinalEnds::Duplicate),
            kb(TcbParams::PerPoint(vec![tcb(0.0, 0.0, 0.0), tcb(0.0, 0.0, 0.1)]), CardinalEnds::Duplicate),
            Spline::Global(GlobalEnds::Closed),
        ] {
            assert!(!no.is_catmull_rom(), "{no:?}");
        }
    }

    /// `segment_count` is what the builders produce, for every kind and end.
    #[test]
    fn spline_segment_count_matches_the_builders() {
        use crate::cardinal::End;
        let ends = [
            CardinalEnds::Open,
            CardinalEnds::Duplicate,
            CardinalEnds::Reflected,
            CardinalEnds::Relaxed,
            CardinalEnds::Bessel,
            CardinalEnds::Closed,
            CardinalEnds::PerEnd { start: End::Open, end: End::Relaxed },
            CardinalEnds::PerEnd { start: End::Reflected, end: End::Open },
        ];
        let mut kinds: Vec<Spline> = vec![
            Spline::Global(GlobalEnds::NATURAL),
            Spline::Global(GlobalEnds::both(EndCondition::NotAKnot)),
            Spline::Global(GlobalEnds::Cyclic),
            Spline::Global(GlobalEnds::Closed),
            Spline::Local { r0: [1.0, 0.0].into(), r1: [0.0, 1.0].into() },
        ];
        for e in ends {
            kinds.push(Spline::Cardinal { tension: 0.3, ends: e, parametrization: Parametrization::Uniform });
            kinds.push(Spline::KochanekBartels { params: TcbParams::Uniform(Tcb::new(0.1, 0.2, 0.3)), ends: e });
            if e.sides().is_none_or(|(a, b)| a != End::Duplicate && b != End::Duplicate) {
                kinds.push(Spline::Cardinal { tension: 0.3, ends: e, parametrization: Parametrization::CENTRIPETAL });
            }
        }
        for ends in [GlobalEnds::NATURAL, GlobalEnds::Closed] {
            kinds.push(Spline::GlobalKnots { ends, knots: crate::tangents::Knots::Spacing(Parametrization::CHORDAL) });
        }
        kinds.push(Spline::GlobalKnots { ends: GlobalEnds::NATURAL, knots: crate::tangents::Knots::Values(vec![0.0, 0.5, 2.0, 2.25]) });
        for n in 4..9 {
            let p = Points::new(&crate::workload::walk(n, 3).iter().map(|p| [p.x, p.y]).collect::<Vec<_>>()).unwrap();
            for k in &kinds {
                if matches!(k, Spline::GlobalKnots { knots: crate::tangents::Knots::Values(_), .. }) && n != 4 {
                    continue;
                }
                let c = k.build(&p).unwrap();
                assert_eq!(c.segment_count(), k.segment_count(n), "{k:?}, {n} points");
                // `has_unit_spans` says what `spans_into` gives (a walk's
                // chords are not all of length 1).
                let mut spans = Vec::new();
                k.spans_into(&p, &mut spans).unwrap();
                assert_eq!(spans.iter().all(|&s| s == 1.0), k.has_unit_spans(), "{k:?}, {n} points: {spans:?}");
            }
        }
    }

    /// The enum builds the same segments as the named constructors.
    #[test]
    fn spline_build_equals_the_constructors() {
        let p = Points::new(&[[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [4.0, 3.0], [5.0, 0.5]]).unwrap();
        let ends = GlobalEnds::both(EndCondition::Bessel);
        assert_eq!(Spline::Global(ends).build(&p).unwrap(), Curve::global(&p, ends).unwrap());
        assert_eq!(Spline::CATMULL_ROM.build(&p).unwrap(), Curve::catmull_rom(&p, CardinalEnds::Duplicate).unwrap());
        let tcb = TcbParams::Uniform(Tcb::new(0.2, -0.3, 0.4));
        let kb = Spline::KochanekBartels { params: tcb.clone(), ends: CardinalEnds::Relaxed };
        assert_eq!(kb.build(&p).unwrap(), Curve::kochanek_bartels(&p, &tcb, CardinalEnds::Relaxed).unwrap());
    }
}

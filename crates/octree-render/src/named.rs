//! Schedules by name: the one mapping from a schedule's name and options to
//! a [`Schedule`], shared by the command line (`octree render --schedule`)
//! and the benchmark's columns, so that both mean the same thing by `area`.
//!
//! Not here: the schedules themselves (`schedule`, `coherent`, `exact`),
//! level of detail (`LodSchedule`, which takes a threshold, not a name), and
//! which flags a command line accepts together (the CLI's own rules).

use crate::coherent::{Coherence, CoherentSchedule, PAPER_SPACING};
use crate::error::{RenderError, RenderErrorKind};
use crate::exact::{EXACT_BLOCK, ExactSchedule};
use crate::schedule::{FullSchedule, Schedule};

/// The names [`schedule_by_name`] knows, in the order the CLI lists them.
pub const SCHEDULE_NAMES: [&str; 4] = ["full", "linear", "area", "exact"];

/// The spacings a schedule accepts (reference rays apart for `linear` and
/// `area`, block side for `exact`).
pub const SPACINGS: std::ops::RangeInclusive<u32> = 2..=16;

/// The schedule called `name` (one of [`SCHEDULE_NAMES`]) with `spacing`
/// (`None`: the schedule's default, [`PAPER_SPACING`] for `linear` and
/// `area`, [`EXACT_BLOCK`] for `exact`) and colour coherence of
/// `colour_tolerance` (0: off).
///
/// # Errors
/// `RenderErrorKind::Options` naming the fault: an unknown name, a spacing
/// outside [`SPACINGS`] or given to `full` (which traces every pixel), a
/// colour tolerance given to `full` or `exact` (which guess no pixel).
pub fn schedule_by_name(
    name: &str,
    spacing: Option<u32>,
    colour_tolerance: u8,
) -> Result<Box<dyn Schedule>, RenderError> {
    let bad = |m: String| Err(RenderError::new(RenderErrorKind::Options(m)));
    if let Some(s) = spacing
        && !SPACINGS.contains(&s)
    {
        return bad(format!(
            "spacing {s} is outside {}..={}",
            SPACINGS.start(),
            SPACINGS.end()
        ));
    }
    let coherent = |kind| CoherentSchedule::new(kind, spacing.unwrap_or(PAPER_SPACING), colour_tolerance);
    Ok(match name {
        "full" | "exact" if colour_tolerance > 0 => {
            return bad(format!(
                "colour tolerance {colour_tolerance}: only the linear and area schedules use it, not {name}"
            ));
        }
        "full" if spacing.is_some() => {
            return bad("spacing: the full schedule traces every pixel and has none".into());
        }
        "full" => Box::new(FullSchedule),
        "linear" => Box::new(coherent(Coherence::Linear)),
        "area" => Box::new(coherent(Coherence::Area)),
        "exact" => Box::new(ExactSchedule::new(spacing.unwrap_or(EXACT_BLOCK))),
        other => {
            return bad(format!(
                "unknown schedule {other:?}; the schedules are {}",
                SCHEDULE_NAMES.join(", ")
            ));
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn name_of(name: &str, spacing: Option<u32>, tolerance: u8) -> String {
        schedule_by_name(name, spacing, tolerance).unwrap().name().to_string()
    }

    fn err_of(name: &str, spacing: Option<u32>, tolerance: u8) -> String {
        match schedule_by_name(name, spacing, tolerance) {
            Err(e) => e.to_string(),
            Ok(s) => panic!("expected an error, got {}", s.name()),
        }
    }

    #[test]
    fn names_map_to_their_schedules() {
        assert_eq!(name_of("full", None, 0), FullSchedule.name());
        assert_eq!(
            name_of("linear", None, 0),
            CoherentSchedule::new(Coherence::Linear, PAPER_SPACING, 0).name()
        );
        assert_eq!(
            name_of("area", Some(8), 12),
            CoherentSchedule::new(Coherence::Area, 8, 12).name()
        );
        assert_eq!(name_of("exact", None, 0), ExactSchedule::new(EXACT_BLOCK).name());
        assert_eq!(name_of("exact", Some(4), 0), ExactSchedule::new(4).name());
    }

    #[test]
    fn options_a_schedule_does_not_use_are_errors() {
        assert!(err_of("fast", None, 0).contains("unknown schedule \"fast\""));
        assert!(err_of("full", Some(4), 0).contains("spacing"));
        assert!(err_of("full", None, 3).contains("not full"));
        assert!(err_of("exact", None, 3).contains("not exact"));
        assert!(err_of("area", Some(1), 0).contains("outside 2..=16"));
        assert!(err_of("linear", Some(17), 0).contains("outside 2..=16"));
    }
}

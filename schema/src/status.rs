//! The values of the run table's status columns (docs/results.md).

use crate::SchemaError;

/// How a run ended: the `status` column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RunStatus {
    /// The flight completed.
    Ok,
    /// The flight left the envelope (a flight outcome, not a fault).
    Failed,
    /// A non-finite state, no gain, an estimator failure, a panic or invalid inputs.
    Error,
}

/// What became of one replan: an entry of the `replan_path` column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ReplanPath {
    /// Solved and converged: the flight switched to the new reference.
    Switched,
    /// Solved but not converged (or no gains for it): the flight kept the active reference.
    Kept,
    /// Not asked: the start lies outside the planner's domain (its state bounds), where the
    /// problem is infeasible by construction; the flight kept the active reference.
    Skipped,
    /// The target was out of reach (the solve stalled) and the flight switched to the nearest
    /// reachable plan over the target, aimed below it (`[flight.replan.fallback]`); or, with
    /// status `converged`, a later replan of a flight flying such a plan, aimed where it goes.
    Fallback,
}

/// How one replan's solve ended: an entry of the `replan_status` column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ReplanStatus {
    /// Converged to the tolerances.
    Converged,
    /// The SCP iteration cap was reached.
    IterationLimit,
    /// The QP subproblem was infeasible.
    Infeasible,
    /// The QP solver failed numerically.
    NumericalFailure,
    /// The plan's wall-time budget was spent.
    TimeLimit,
    /// The merit stopped improving while the iterate was infeasible.
    Stalled,
    /// Not asked (the start lies outside the planner's state bounds).
    Skipped,
    /// The problem could not be posed or solved at all (the replan record's note says why).
    Error,
}

macro_rules! names {
    ($ty:ident, $what:literal, $($v:ident => $s:literal),+ $(,)?) => {
        impl $ty {
            /// Every value, in the order of the docs.
            pub const ALL: &'static [$ty] = &[$($ty::$v),+];

            /// The name stored in the results.
            pub fn as_str(self) -> &'static str {
                match self {
                    $($ty::$v => $s),+
                }
            }
        }

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl serde::Serialize for $ty {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.as_str())
            }
        }

        impl<'de> serde::Deserialize<'de> for $ty {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let s = String::deserialize(d)?;
                s.parse().map_err(serde::de::Error::custom)
            }
        }

        impl std::str::FromStr for $ty {
            type Err = SchemaError;

            fn from_str(s: &str) -> Result<Self, SchemaError> {
                match s {
                    $($s => Ok($ty::$v),)+
                    other => Err(SchemaError::Value(format!(
                        concat!("unknown ", $what, " `{}` (expected one of: {})"),
                        other,
                        [$($s),+].join(", ")
                    ))),
                }
            }
        }
    };
}

names!(RunStatus, "run status", Ok => "ok", Failed => "failed", Error => "error");
names!(ReplanPath, "replan path", Switched => "switched", Kept => "kept", Skipped => "skipped", Fallback => "fallback");
names!(
    ReplanStatus, "replan status",
    Converged => "converged",
    IterationLimit => "iteration_limit",
    Infeasible => "infeasible",
    NumericalFailure => "numerical_failure",
    TimeLimit => "time_limit",
    Stalled => "stalled",
    Skipped => "skipped",
    Error => "error",
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_ones_are_refused() {
        for s in RunStatus::ALL {
            assert_eq!(s.as_str().parse::<RunStatus>().unwrap(), *s);
        }
        for s in ReplanStatus::ALL {
            assert_eq!(s.as_str().parse::<ReplanStatus>().unwrap(), *s);
        }
        for s in ReplanPath::ALL {
            assert_eq!(s.as_str().parse::<ReplanPath>().unwrap(), *s);
        }
        let e = "error: x".parse::<ReplanStatus>().unwrap_err().to_string();
        assert!(e.contains("converged, iteration_limit"), "{e}");
        assert!("OK".parse::<RunStatus>().is_err());
        assert_eq!(
            serde_json::to_string(&ReplanStatus::TimeLimit).unwrap(),
            "\"time_limit\""
        );
        assert_eq!(
            serde_json::from_str::<RunStatus>("\"failed\"").unwrap(),
            RunStatus::Failed
        );
    }
}

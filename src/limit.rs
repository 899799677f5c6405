//! Size limits: every stage that can blow up is bounded before, or while, it
//! is built, and refused with an `opq::limit` diagnostic that states the size, the limit,
//! the declarations that drive it and how to raise it. Large tables are reserved
//! fallibly, so that running out of memory is the same diagnostic, never an abort.

use crate::diag::{Code, Diagnostic, Span};

/// The smallest default of `--max-states`, whatever the machine's memory (and the
/// default where the memory cannot be read).
pub const DEFAULT_MAX_STATES: usize = 2_000_000;

/// Memory the default allows per state of the limit: a whole compile peaks at about
/// 700 bytes per product state (docs/performance.md), and the default spends half of
/// the machine's memory, so what it accepts fits with room to spare.
pub const BYTES_PER_STATE: u64 = 1024;

/// The default of `--max-states`: one state per [`BYTES_PER_STATE`] of half the
/// machine's memory (its RAM, or its cgroup's limit if lower), never below
/// [`DEFAULT_MAX_STATES`]. Read once per process.
pub fn default_max_states() -> usize {
    static DEFAULT: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *DEFAULT.get_or_init(|| match machine_memory() {
        Some(bytes) => usize::try_from(bytes / 2 / BYTES_PER_STATE).unwrap_or(usize::MAX).max(DEFAULT_MAX_STATES),
        None => DEFAULT_MAX_STATES,
    })
}

/// The memory this process may use, in bytes: `MemTotal` from `/proc/meminfo`, lowered
/// to the cgroup's `memory.max` when that is a number. `None` off Linux.
pub fn machine_memory() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kib: u64 =
        meminfo.lines().find_map(|l| l.strip_prefix("MemTotal:"))?.trim().trim_end_matches("kB").trim().parse().ok()?;
    let total = kib.saturating_mul(1024);
    let cgroup = std::fs::read_to_string("/sys/fs/cgroup/memory.max").ok().and_then(|s| s.trim().parse::<u64>().ok());
    Some(cgroup.map_or(total, |c| c.min(total)))
}

/// Entries (transitions, subset members) allowed per state in the largest tables.
pub const ENTRIES_PER_STATE: usize = 64;

/// The limits of one compilation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// The most states any built structure may have (`--max-states`).
    pub max_states: usize,
}

/// The default follows the machine's memory ([`default_max_states`]).
impl Default for Limits {
    fn default() -> Self {
        Limits { max_states: default_max_states() }
    }
}

impl Limits {
    /// No limit (for tests and callers that bound their inputs themselves).
    pub const NONE: Limits = Limits { max_states: usize::MAX / ENTRIES_PER_STATE };

    /// The most entries of a table (a dense transition table, the members of all subsets).
    pub fn max_entries(&self) -> usize {
        self.max_states.saturating_mul(ENTRIES_PER_STATE)
    }
}

/// A limit reached while building, before it becomes a diagnostic (the stage knows what
/// it builds; the pipeline knows the declarations).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Exceeded {
    /// What grew too large, e.g. "the opaque-observation DFA's subset construction".
    pub what: String,
    /// The size reached or estimated, and the limit, in the same unit.
    pub size: u64,
    pub limit: u64,
    /// The unit: "states" or "table entries".
    pub unit: &'static str,
    /// True when the size is an estimate made before building; false when the stage
    /// stopped at the limit while building.
    pub estimate: bool,
    /// An allocation failed (the machine's memory, not `--max-states`, was the limit).
    pub out_of_memory: bool,
    /// The estimate stopped counting past the limit: the size is at least `size`.
    pub at_least: bool,
}

impl Exceeded {
    pub fn states(what: impl Into<String>, size: u64, limit: usize, estimate: bool) -> Exceeded {
        Exceeded {
            what: what.into(),
            size,
            limit: limit as u64,
            unit: "states",
            estimate,
            out_of_memory: false,
            at_least: false,
        }
    }
    pub fn entries(what: impl Into<String>, size: u64, limit: usize) -> Exceeded {
        Exceeded {
            what: what.into(),
            size,
            limit: limit as u64,
            unit: "table entries",
            estimate: false,
            out_of_memory: false,
            at_least: false,
        }
    }

    /// An estimate of `size` entries made before building, against a `limit` in entries;
    /// `complete` false when the count stopped early, so that `size` is a lower bound.
    pub fn estimated_entries(what: impl Into<String>, size: u64, limit: usize, complete: bool) -> Exceeded {
        Exceeded {
            what: what.into(),
            size,
            limit: limit as u64,
            unit: "entries",
            estimate: true,
            out_of_memory: false,
            at_least: !complete,
        }
    }
    pub fn memory(what: impl Into<String>, size: u64) -> Exceeded {
        Exceeded {
            what: what.into(),
            size,
            limit: 0,
            unit: "bytes",
            estimate: false,
            out_of_memory: true,
            at_least: false,
        }
    }

    /// What was refused, in one line (the diagnostic's message).
    pub fn message(&self) -> String {
        if self.out_of_memory {
            format!("{}: out of memory reserving {} {}", self.what, group(self.size), self.unit)
        } else if self.estimate {
            format!(
                "{} would have {} {} {}, over the limit of {}",
                self.what,
                if self.at_least { "more than" } else { "about" },
                group(self.size),
                self.unit,
                group(self.limit)
            )
        } else {
            format!("{} passed the limit of {} {} while being built", self.what, group(self.limit), self.unit)
        }
    }

    /// The diagnostic, pointing at the declarations that drive the size.
    pub fn diagnostic(&self, drivers: &[(Span, String)], limits: Limits) -> Diagnostic {
        let message = self.message();
        let mut d = Diagnostic::error(Code::Limit, message);
        let mut drivers = drivers.iter();
        if let Some((sp, label)) = drivers.next() {
            d = d.at(*sp, label.clone());
        }
        for (sp, label) in drivers {
            d = d.also(*sp, label.clone());
        }
        let raise = limits.max_states.saturating_mul(4).max(1);
        let now = if limits.max_states == default_max_states() {
            format!("now {}, the default for this machine's memory", group(limits.max_states as u64))
        } else {
            format!("now {}", group(limits.max_states as u64))
        };
        d.help(format!(
            "make the marked declarations smaller, or raise the limit with `--max-states {raise}` ({now}; tables may hold {ENTRIES_PER_STATE} entries per state) if the machine has the memory"
        ))
    }
}

/// `1234567` as `1,234,567`.
pub fn group(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// Reserves room for `additional` more items, or says which table could not grow.
pub fn reserve<T>(v: &mut Vec<T>, additional: usize, what: &str) -> Result<(), Exceeded> {
    v.try_reserve(additional)
        .map_err(|_| Exceeded::memory(what, (v.len() + additional).saturating_mul(std::mem::size_of::<T>()) as u64))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_grouped_and_the_help_says_how_to_raise() {
        assert_eq!(group(0), "0");
        assert_eq!(group(999), "999");
        assert_eq!(group(1000), "1,000");
        assert_eq!(group(2_000_000), "2,000,000");
        let d = Exceeded::states("the product MDP", 5_000_000, 2_000_000, true)
            .diagnostic(&[(Span::new(0, 4), "a grid".into())], Limits { max_states: 2_000_000 });
        assert_eq!(d.code, Code::Limit);
        assert!(d.message.contains("5,000,000") && d.message.contains("2,000,000"), "{}", d.message);
        assert!(d.help.unwrap().contains("--max-states 8000000"));
        // The default follows the memory, and the help says so.
        let d = Exceeded::states("the product MDP", u64::MAX, default_max_states(), true)
            .diagnostic(&[(Span::new(0, 4), "a grid".into())], Limits::default());
        assert!(d.help.unwrap().contains("the default for this machine's memory"));
        assert!(default_max_states() >= DEFAULT_MAX_STATES);
        // Above the floor, what the default accepts fits in half of the memory.
        if let Some(bytes) = machine_memory() {
            let d = default_max_states() as u64;
            assert!(d == DEFAULT_MAX_STATES as u64 || d * BYTES_PER_STATE <= bytes / 2, "{d} states, {bytes} bytes");
        }
        let mut v: Vec<u64> = Vec::new();
        assert!(reserve(&mut v, usize::MAX / 16, "a table").is_err(), "an impossible reservation is an error");
    }
}

//! One switching leg of a modulator, as its statistics see it: the level in force, the level
//! changes since the start and those of a recent window of ticks, and the watch on the loop
//! filter's signal that detects an overload. A per-leg modulator has one; a three-phase one
//! has one per phase.

use std::collections::VecDeque;

/// The level in force and the changes between consecutive ticks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Leg {
    /// The last tick's level (before the first tick: the level a caller chose to show).
    pub level: f64,
    /// Level changes between consecutive ticks since the start.
    pub switch_count: u64,
    /// The ticks (indices) at which the level changed, within the last window of ticks.
    pub recent: RecentChanges,
}

impl Leg {
    /// A leg at rest at `level`: no changes counted.
    pub fn new(level: f64) -> Leg {
        Leg {
            level,
            switch_count: 0,
            recent: RecentChanges::default(),
        }
    }

    /// Level changes per second over `elapsed` seconds (0 before any time has passed).
    pub fn switching_rate(&self, elapsed: f64) -> f64 {
        if elapsed > 0.0 {
            self.switch_count as f64 / elapsed
        } else {
            0.0
        }
    }
}

/// The ticks of the level changes within a window of the last ticks, oldest first.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecentChanges {
    ticks: VecDeque<u64>,
}

impl RecentChanges {
    /// The window of one signal period at clock `fs`: round(fs/f) ticks (at least 1); every
    /// tick if f is 0.
    pub fn window(fs: f64, f: f64) -> u64 {
        let w = (fs / f).round();
        if w.is_finite() && w < u64::MAX as f64 {
            (w as u64).max(1)
        } else {
            u64::MAX
        }
    }

    /// Notes changes at ticks `first + o` for the offsets `o` (increasing, after the ticks
    /// held) at or after `from`, in bulk: a step's changes arrive as one slice.
    pub fn extend(&mut self, first: u64, offsets: &[u64], from: u64) {
        let start = offsets.partition_point(|&o| o < from);
        self.ticks
            .extend(offsets[start..].iter().map(|&o| first + o));
    }

    /// Forgets the changes that left the window of `window` ticks before `next_tick`.
    pub fn trim(&mut self, next_tick: u64, window: u64) {
        let oldest = next_tick.saturating_sub(window);
        // With one tick per step at most one change leaves (two looks); after a block step
        // hundreds may: a binary search finds where they end.
        match (self.ticks.front(), self.ticks.get(1)) {
            (Some(&k), _) if k >= oldest => {}
            (Some(_), Some(&k)) if k >= oldest => {
                self.ticks.pop_front();
            }
            _ => {
                let gone = self.ticks.partition_point(|&k| k < oldest);
                self.ticks.drain(..gone);
            }
        }
    }

    /// Changes per second at clock `fs` over the last `window` ticks before `next_tick` (all
    /// ticks while fewer have run).
    pub fn rate(&self, fs: f64, window: u64, next_tick: u64) -> f64 {
        let span = window.min(next_tick);
        if span == 0 {
            return 0.0;
        }
        self.ticks.len() as f64 * fs / span as f64
    }

    pub fn len(&self) -> usize {
        self.ticks.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ticks.is_empty()
    }

    pub fn clear(&mut self) {
        self.ticks.clear();
    }

    /// The ticks held, oldest first (for a saved state).
    pub fn iter(&self) -> impl Iterator<Item = &u64> {
        self.ticks.iter()
    }

    /// The changes at `ticks` (increasing), as [`RecentChanges::iter`] gave them.
    pub fn from_ticks(ticks: impl IntoIterator<Item = u64>) -> RecentChanges {
        RecentChanges {
            ticks: ticks.into_iter().collect(),
        }
    }
}

/// The watch on the loop filter's output y: its largest magnitude, the stability bound beyond
/// which the loop has left its stable regime, and whether that has happened.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OverloadWatch {
    /// The bound on |y| (0 until set).
    pub bound: f64,
    /// The largest |y| seen.
    pub peak: f64,
    /// Whether |y| has exceeded the bound.
    pub overloaded: bool,
}

impl OverloadWatch {
    /// Margin to the bound, relative to it: (bound − peak)/bound.
    pub fn margin(&self) -> f64 {
        (self.bound - self.peak) / self.bound
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_is_one_period_and_every_tick_without_a_frequency() {
        assert_eq!(RecentChanges::window(100_000.0, 50.0), 2000);
        assert_eq!(RecentChanges::window(100_000.0, 60_000.0), 2);
        assert_eq!(RecentChanges::window(100_000.0, 300_000.0), 1);
        assert_eq!(RecentChanges::window(100_000.0, 0.0), u64::MAX);
    }

    #[test]
    fn recent_rate_counts_the_changes_inside_the_window() {
        let mut r = RecentChanges::default();
        r.extend(0, &[1, 5, 9, 12], 0);
        // ticks 0..13 run, window 8: changes at 5..=12 count, three of them (5 left at trim)
        r.trim(13, 8);
        assert_eq!(r.iter().copied().collect::<Vec<_>>(), [5, 9, 12]);
        assert_eq!(r.rate(1000.0, 8, 13), 3.0 * 1000.0 / 8.0);
        // fewer ticks run than the window: over the ticks run
        assert_eq!(r.rate(1000.0, 100, 13), 3.0 * 1000.0 / 13.0);
        assert_eq!(RecentChanges::default().rate(1000.0, 8, 0), 0.0);
        assert_eq!(RecentChanges::from_ticks(r.iter().copied()), r);
        // in bulk: offsets from tick 20, those before offset 3 left out
        r.extend(20, &[1, 3, 4, 9], 3);
        assert_eq!(
            r.iter().copied().collect::<Vec<_>>(),
            [5, 9, 12, 23, 24, 29]
        );
        r.trim(30, 7);
        assert_eq!(r.iter().copied().collect::<Vec<_>>(), [23, 24, 29]);
    }

    #[test]
    fn switching_rate_is_changes_per_second() {
        let mut leg = Leg::new(1.0);
        assert_eq!(leg.switching_rate(0.0), 0.0);
        leg.switch_count = 30;
        assert_eq!(leg.switching_rate(0.5), 60.0);
    }
}

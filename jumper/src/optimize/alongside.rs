//! Two starts of the SQP method side by side: one on the calling thread,
//! one on a scoped thread, each with its own best. The SQP keeps little
//! more than one core busy (its QP solves are serial), so on two cores the
//! pair takes about as long as one start. The other thread's progress
//! crosses over a channel, and the caller's callback sees one run: the
//! evaluations of both starts and the better of their bests.

use super::{Best, Optimizer, Phase, Progress, StartBudget, StartContext, StartRun, better_best};

/// A progress report of a start running on another thread, owned so that
/// it can cross to the thread that reports to the caller; `best` is that
/// start's best when the report improved it.
struct Relayed {
    phase: Phase,
    generation: usize,
    evaluations: usize,
    seconds: f64,
    budget_fraction: f64,
    sigma: f64,
    epsilon: f64,
    improved: bool,
    generation_height: f64,
    generation_violation: f64,
    median_violation: f64,
    best: Option<Best>,
}

impl Relayed {
    fn of(p: &Progress) -> Self {
        Relayed {
            phase: p.phase,
            generation: p.generation,
            evaluations: p.evaluations,
            seconds: p.seconds,
            budget_fraction: p.budget_fraction,
            sigma: p.sigma,
            epsilon: p.epsilon,
            improved: p.improved,
            generation_height: p.generation_height,
            generation_violation: p.generation_violation,
            median_violation: p.median_violation,
            best: p.improved.then(|| p.best.clone()),
        }
    }

    /// The report as the caller sees it: `evaluations` counted over both
    /// starts, `best` the better of the two starts' bests.
    fn progress<'a>(&self, evaluations: usize, best: &'a Best, improved: bool) -> Progress<'a> {
        Progress {
            phase: self.phase,
            generation: self.generation,
            evaluations,
            seconds: self.seconds,
            budget_fraction: self.budget_fraction,
            sigma: self.sigma,
            epsilon: self.epsilon,
            improved,
            generation_height: self.generation_height,
            generation_violation: self.generation_violation,
            median_violation: self.median_violation,
            best,
        }
    }
}

/// The better of two bests (`a` on a tie).
fn better_of<'a>(a: &'a Best, b: &'a Best) -> &'a Best {
    if better_best(&b.assessment, &a.assessment) {
        b
    } else {
        a
    }
}

/// Merges the progress of two starts running side by side into the
/// caller's callback: each report goes out with the evaluations of both
/// starts and the better of their bests.
struct SideBySide<'p> {
    progress: &'p mut dyn FnMut(&Progress),
    /// Evaluations at the starts' beginning.
    e0: usize,
    /// The latest evaluations count of each start.
    latest: [usize; 2],
    /// The other thread's start's best as last relayed.
    other_best: Best,
}

impl SideBySide<'_> {
    /// Passes on report `r` of start `from` (0: this thread's, 1: the other's),
    /// with `own_best` this thread's start's best.
    fn relay(&mut self, from: usize, r: &Relayed, own_best: &Best) {
        self.latest[from] = r.evaluations;
        if from == 1
            && let Some(b) = &r.best
        {
            self.other_best = b.clone();
        }
        let total = self.latest[0] + self.latest[1] - self.e0;
        let shown = better_of(own_best, &self.other_best);
        let from_shown = if from == 0 {
            std::ptr::eq(shown, own_best)
        } else {
            std::ptr::eq(shown, &self.other_best)
        };
        (self.progress)(&r.progress(total, shown, r.improved && from_shown));
    }
}

impl Optimizer {
    /// Starts `ks[0]` (on this thread) and `ks[1]` (on another) side by
    /// side, each with `budget`; each keeps its own
    /// best, and `best` ends as the better of the two. The second start's
    /// evaluations are counted after the first's (its best's `evaluation`
    /// too).
    pub(super) fn run_side_by_side(
        &self,
        cx: &StartContext,
        ks: [usize; 2],
        budget: StartBudget,
        best: &mut Best,
        progress: &mut dyn FnMut(&Progress),
    ) -> [StartRun; 2] {
        let e0 = budget.e0;
        let (sender, receiver) = std::sync::mpsc::channel::<Relayed>();
        let mut merged = SideBySide {
            progress,
            e0,
            latest: [e0; 2],
            other_best: best.clone(),
        };
        let initial = best.clone();
        let (own, (other, other_best)) = std::thread::scope(|scope| {
            let other = scope.spawn(move || {
                let mut other_best = initial;
                let mut send = |p: &Progress| {
                    // The receiver lives until this thread is joined.
                    let _ = sender.send(Relayed::of(p));
                };
                let run = self.run_start(cx, ks[1], budget, &mut other_best, &mut send);
                (run, other_best)
            });
            let mut forward = |p: &Progress| {
                while let Ok(r) = receiver.try_recv() {
                    merged.relay(1, &r, p.best);
                }
                merged.relay(0, &Relayed::of(p), p.best);
            };
            let own = self.run_start(cx, ks[0], budget, best, &mut forward);
            // The other start's reports until it ends (its sender drops).
            while let Ok(r) = receiver.recv() {
                merged.relay(1, &r, best);
            }
            let joined = other
                .join()
                .unwrap_or_else(|e| std::panic::resume_unwind(e));
            (own, joined)
        });
        let other = merge_alongside(&own, other, other_best, e0, best);
        [own, other]
    }
}

/// Counts the start that ran alongside after the first (`own`; both began
/// at evaluation `e0`) and keeps its best in `best` if better. Returns the
/// other start's run with the evaluations of both.
fn merge_alongside(
    own: &StartRun,
    other: StartRun,
    other_best: Best,
    e0: usize,
    best: &mut Best,
) -> StartRun {
    let own_used = own.evaluations - e0;
    if better_best(&other_best.assessment, &best.assessment) {
        *best = Best {
            evaluation: other_best.evaluation + own_used,
            ..other_best
        };
    }
    StartRun {
        evaluations: other.evaluations + own_used,
        report: other.report,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::{Assessment, Violations};

    /// A best whose only distinguishing numbers are its height and violation.
    fn best(height: f64, violation: f64, evaluation: usize, phase: Phase) -> Best {
        let settings =
            crate::statics::initial_settings(crate::settings::Pose::default(), false, false)
                .unwrap();
        Best {
            settings,
            assessment: Assessment {
                height,
                violations: Violations::default(),
                violation,
                search_height: height,
                search_violation: violation,
                summary: None,
                error: None,
            },
            evaluation,
            phase,
        }
    }

    fn run(evaluations: usize) -> StartRun {
        StartRun {
            evaluations,
            report: None,
        }
    }

    #[test]
    fn the_start_alongside_is_counted_after_the_first_and_its_better_best_kept() {
        // Both began at evaluation 10; the first used 90, the other 40.
        let own = run(100);
        let mut kept = best(0.29, 0.0, 95, Phase::Start(0));
        let other = merge_alongside(
            &own,
            run(50),
            best(0.30, 0.0, 45, Phase::Start(2)),
            10,
            &mut kept,
        );
        assert_eq!(other.evaluations, 10 + 90 + 40);
        assert_eq!((kept.phase, kept.evaluation), (Phase::Start(2), 45 + 90));
        assert_eq!(kept.assessment.height, 0.30);
        // A higher but infeasible jump does not replace a feasible one.
        let mut kept = best(0.29, 0.0, 95, Phase::Start(0));
        merge_alongside(
            &own,
            run(50),
            best(0.35, 2.0, 45, Phase::Start(2)),
            10,
            &mut kept,
        );
        assert_eq!((kept.phase, kept.evaluation), (Phase::Start(0), 95));
    }

    #[test]
    fn side_by_side_progress_shows_the_better_best_and_both_starts_evaluations() {
        let mut shown: Vec<(usize, f64, bool)> = Vec::new();
        let mut record =
            |p: &Progress| shown.push((p.evaluations, p.best.assessment.height, p.improved));
        let initial = best(-0.2, 80.0, 1, Phase::Initial);
        let mut merged = SideBySide {
            progress: &mut record,
            e0: 1,
            latest: [1; 2],
            other_best: initial.clone(),
        };
        let report = |b: &Best, evaluations: usize, improved: bool| {
            Relayed::of(&Progress {
                phase: b.phase,
                generation: 1,
                evaluations,
                seconds: 0.0,
                budget_fraction: 0.0,
                sigma: 0.0,
                epsilon: 0.0,
                improved,
                generation_height: b.assessment.height,
                generation_violation: b.assessment.violation,
                median_violation: b.assessment.violation,
                best: b,
            })
        };
        let own = best(0.25, 0.0, 20, Phase::Start(0));
        let other = best(0.28, 0.0, 30, Phase::Start(2));
        // This thread's start improves first, then the other's overtakes it.
        merged.relay(0, &report(&own, 21, true), &own);
        merged.relay(1, &report(&other, 31, true), &own);
        // A later report of this thread's start: the other's best stays shown.
        merged.relay(0, &report(&own, 41, false), &own);
        // A report of the other start that does not improve keeps its best.
        merged.relay(1, &report(&initial, 51, false), &own);
        drop(merged);
        assert_eq!(
            shown,
            [
                (21, 0.25, true),
                (21 + 31 - 1, 0.28, true),
                (41 + 31 - 1, 0.28, false),
                (41 + 51 - 1, 0.28, false),
            ]
        );
    }
}

//! Progress of a run on stderr. On a terminal: indicatif bars, one for the study (tasks done of
//! total, cached, failed, ETA) and one per running task (kind, point, simulated time t/t_end,
//! particle-steps/s). Otherwise (CI logs, pipes; indicatif would hide its bars there) plain
//! lines: one per finished simulation segment and per failure, and a status line at most every
//! few seconds for the rest, so logs stay readable for studies of thousands of tasks.
//!
//! The ETA is `plan`'s cost model, not a count of tasks: the particle-steps the simulation
//! segments still have to do ([`crate::cost::model_steps`] times the particles; running
//! segments count the part of their time still to simulate) at the rate in particle-steps per
//! second this run has achieved so far ([`Work`]). Analysis tasks count nothing, as in `plan`.

// Progress is what this module prints, on stderr.
#![allow(clippy::print_stderr)]

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use petgraph::graph::NodeIndex;

use crate::cost::model_steps;
use crate::graph::{Graph, Spec};

/// How often plain mode prints a status line for tasks that get no line of their own.
const PLAIN_EVERY: Duration = Duration::from_secs(5);

/// The run's progress display, shared by the workers.
pub struct Progress<'g> {
    graph: &'g Graph,
    total: usize,
    started: Instant,
    bars: Option<(MultiProgress, ProgressBar)>,
    state: Mutex<State>,
    work: std::sync::Arc<Mutex<Work>>,
    /// Per node: the segment's (start time, end time) where it is a simulation to run.
    segments: Vec<Option<(f64, f64)>>,
}

/// The simulation work of a run in the cost model's particle-steps: what each segment still to
/// run costs, and how much of it is done.
#[derive(Debug, Default)]
pub struct Work {
    /// Modelled particle-steps of every node (0 for all but the simulations to run).
    of: Vec<f64>,
    /// Their sum.
    total: f64,
    /// Of the nodes that finished (done, cached, failed or stopped: none is left to do).
    finished: f64,
    /// The part done (0 to 1) of each running node.
    running: std::collections::BTreeMap<usize, f64>,
}

impl Work {
    /// Work of nodes with these modelled particle-steps.
    pub fn new(of: Vec<f64>) -> Work {
        let total = of.iter().fold(0.0, |a, b| a + b);
        Work {
            of,
            total,
            ..Work::default()
        }
    }

    /// Node `n` has done `part` (0 to 1) of its work.
    pub fn advance(&mut self, n: usize, part: f64) {
        self.running.insert(n, part.clamp(0.0, 1.0));
    }

    /// Node `n` ended: nothing of it is left to do.
    pub fn finish(&mut self, n: usize) {
        self.running.remove(&n);
        self.finished += self.of.get(n).copied().unwrap_or(0.0);
    }

    /// Node `n` will not be run here (found cached after all, failed, stopped, or skipped for
    /// a failure): its work leaves the total instead of counting as done at this run's rate.
    pub fn discard(&mut self, n: usize) {
        self.running.remove(&n);
        if let Some(of) = self.of.get_mut(n) {
            self.total -= *of;
            *of = 0.0;
        }
    }

    /// Particle-steps done so far.
    pub fn done(&self) -> f64 {
        let running = self.running.iter();
        running.fold(self.finished, |a, (&n, &part)| {
            a + part * self.of.get(n).copied().unwrap_or(0.0)
        })
    }

    /// Seconds left after `elapsed` seconds: the particle-steps still to do at the rate done so
    /// far; None until some are done (no rate yet).
    pub fn eta(&self, elapsed: f64) -> Option<f64> {
        let done = self.done();
        (done > 0.0 && elapsed > 0.0).then(|| (self.total - done).max(0.0) * elapsed / done)
    }
}

/// The ETA of `work` in a run started at `started`, as text.
fn eta_text(work: &Mutex<Work>, started: Instant) -> String {
    let elapsed = started.elapsed().as_secs_f64();
    human_eta(work.lock().ok().and_then(|w| w.eta(elapsed)))
}

/// `Some(3723 s)` as `1h 2m`, `125 s` as `2m 5s`, None as `?`.
fn human_eta(eta: Option<f64>) -> String {
    let Some(s) = eta.filter(|s| s.is_finite()) else {
        return "?".to_owned();
    };
    let s = s.round() as u64;
    match (s / 3600, s % 3600 / 60, s % 60) {
        (0, 0, sec) => format!("{sec}s"),
        (0, m, sec) => format!("{m}m {sec}s"),
        (h, m, _) => format!("{h}h {m}m"),
    }
}

#[derive(Default)]
struct State {
    done: usize,
    cached: usize,
    failed: usize,
    last_line: Option<Instant>,
}

/// The display of one running task.
pub struct TaskProgress {
    bar: Option<ProgressBar>,
    label: String,
    last: Mutex<Instant>,
    node: usize,
    /// (start, end) time of its segment where it is a simulation.
    segment: Option<(f64, f64)>,
    work: std::sync::Arc<Mutex<Work>>,
    /// The run's bar, whose prefix is the ETA, and when the run started.
    main: Option<ProgressBar>,
    started: Instant,
}

fn style(template: &str) -> ProgressStyle {
    // The templates are constants; a bad one falls back to the default style, never a panic.
    ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar())
}

impl<'g> Progress<'g> {
    /// The progress of running the nodes of `graph` marked in `to_run`: bars when stderr is a
    /// terminal, plain lines otherwise.
    pub fn new(graph: &'g Graph, to_run: &[bool]) -> Progress<'g> {
        let total = to_run.iter().filter(|r| **r).count();
        let segments: Vec<Option<(f64, f64)>> = graph
            .dag
            .node_indices()
            .map(|i| match &graph.dag[i].spec {
                Spec::Simulate { cost, t_end, .. } if to_run[i.index()] => {
                    Some((cost.t_start, *t_end))
                }
                _ => None,
            })
            .collect();
        let of = graph
            .dag
            .node_indices()
            .map(|i| match &graph.dag[i].spec {
                Spec::Simulate {
                    engine,
                    t_end,
                    cost,
                    ..
                } if to_run[i.index()] => {
                    (cost.nx as f64).powi(3) * model_steps(engine, cost, *t_end)
                }
                _ => 0.0,
            })
            .collect();
        let bars = std::io::stderr().is_terminal().then(|| {
            let mp = MultiProgress::with_draw_target(ProgressDrawTarget::stderr_with_hz(5));
            let main = mp.add(ProgressBar::new(total as u64));
            main.set_style(style(
                "{elapsed_precise} [{bar:30}] {pos}/{len} tasks {msg} (ETA {prefix})",
            ));
            main.set_prefix("?");
            (mp, main)
        });
        Progress {
            graph,
            total,
            started: Instant::now(),
            bars,
            state: Mutex::new(State::default()),
            work: std::sync::Arc::new(Mutex::new(Work::new(of))),
            segments,
        }
    }

    /// The ETA now, as text.
    fn eta(&self) -> String {
        eta_text(&self.work, self.started)
    }

    /// Task `node` (labelled `label`) starts.
    pub fn start(&self, node: NodeIndex, label: &str) -> TaskProgress {
        let bar = self.bars.as_ref().map(|(mp, _)| {
            let b = mp.add(ProgressBar::new_spinner());
            b.set_style(style("  {spinner} {msg}"));
            b.set_message(label.to_owned());
            b.enable_steady_tick(Duration::from_millis(200));
            b
        });
        TaskProgress {
            bar,
            label: label.to_owned(),
            last: Mutex::new(Instant::now()),
            node: node.index(),
            segment: self.segments.get(node.index()).copied().flatten(),
            work: self.work.clone(),
            main: self.bars.as_ref().map(|(_, main)| main.clone()),
            started: self.started,
        }
    }

    /// A task ended: `status` is done, cached or FAILED.
    pub fn finish(&self, task: TaskProgress, status: &str, took: Duration, always_line: bool) {
        let Ok(mut s) = self.state.lock() else { return };
        match status {
            "done" => s.done += 1,
            "cached" => s.cached += 1,
            "interrupted" => {}
            _ => s.failed += 1,
        }
        let finished = s.done + s.cached + s.failed;
        if let Ok(mut w) = self.work.lock() {
            match status {
                "done" => w.finish(task.node),
                "FAILED" => {
                    // Its dependents are skipped: their work goes too.
                    let mut dfs =
                        petgraph::visit::Dfs::new(&self.graph.dag, NodeIndex::new(task.node));
                    while let Some(d) = dfs.next(&self.graph.dag) {
                        w.discard(d.index());
                    }
                }
                _ => w.discard(task.node),
            }
        }
        if let Some(b) = task.bar {
            b.finish_and_clear();
        }
        if let Some((mp, main)) = &self.bars {
            main.set_position(finished as u64);
            main.set_message(format!("({} cached, {} failed)", s.cached, s.failed));
            main.set_prefix(self.eta());
            if status == "FAILED" {
                let _ = mp.println(format!("FAILED {}", task.label));
            }
            return;
        }
        let now = Instant::now();
        let due = s.last_line.is_none_or(|t| now - t >= PLAIN_EVERY);
        if always_line || status == "FAILED" || due || finished == self.total {
            s.last_line = Some(now);
            eprintln!(
                "[{finished}/{}] {status} {} ({:.2} s; {} cached, {} failed, {:.0} s elapsed, \
                 ETA {})",
                self.total,
                task.label,
                took.as_secs_f64(),
                s.cached,
                s.failed,
                self.started.elapsed().as_secs_f64(),
                self.eta()
            );
        }
    }

    /// Clear the bars at the end.
    pub fn close(&self) {
        if let Some((_, main)) = &self.bars {
            main.finish_and_clear();
        }
    }
}

impl TaskProgress {
    /// A simulation reached time `t` of `t_end` at `rate` particle-steps per second.
    pub fn simulated(&self, t: f64, t_end: f64, rate: f64) {
        if let (Some((t0, t1)), Ok(mut w)) = (self.segment, self.work.lock()) {
            w.advance(self.node, if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 });
        }
        let Some(bar) = &self.bar else { return };
        // Redrawing is cheap, formatting every step is not: a few updates per second suffice.
        let Ok(mut last) = self.last.lock() else {
            return;
        };
        if last.elapsed() < Duration::from_millis(200) {
            return;
        }
        *last = Instant::now();
        if let Some(main) = &self.main {
            main.set_prefix(eta_text(&self.work, self.started));
        }
        bar.set_message(format!(
            "{}  t = {t:.3}/{t_end}  {:.3e} particle-steps/s",
            self.label, rate
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ETA is the particle-steps left at the rate achieved, not the tasks left: with a
    /// small and a large segment (1 : 63 particle-steps), finishing the small one in 1 s
    /// leaves 63 s, not the 1 s of "one task done, one to go".
    #[test]
    fn eta_is_the_particle_steps_left_at_the_measured_rate() {
        let mut w = Work::new(vec![1e3, 0.0, 63e3]);
        assert_eq!(w.eta(1.0), None, "no rate before anything is done");
        w.finish(0);
        assert_eq!(w.eta(1.0), Some(63.0));
        // Half of the large one done after 1 + 31.5 s: 32.5e3 particle-steps in 32.5 s.
        w.advance(2, 0.5);
        assert_eq!(w.done(), 32.5e3);
        assert_eq!(w.eta(32.5), Some(31.5));
        // An analysis task (no simulation) changes nothing; the last segment ends it.
        w.finish(1);
        assert_eq!(w.eta(32.5), Some(31.5));
        w.finish(2);
        assert_eq!(w.eta(64.0), Some(0.0));
        // Work that will not be done here leaves the total: 1e3 done in 1 s, 2e3 dropped.
        let mut w = Work::new(vec![1e3, 2e3, 3e3]);
        w.finish(0);
        w.advance(1, 0.5);
        w.discard(1);
        assert_eq!(w.eta(1.0), Some(3.0));
        // A part beyond the segment (the last step passes t_end) is capped.
        let mut w = Work::new(vec![10.0]);
        w.advance(0, 1.2);
        assert_eq!(w.done(), 10.0);
    }

    #[test]
    fn eta_text_is_short() {
        assert_eq!(human_eta(None), "?");
        assert_eq!(human_eta(Some(42.4)), "42s");
        assert_eq!(human_eta(Some(125.0)), "2m 5s");
        assert_eq!(human_eta(Some(3723.0)), "1h 2m");
        assert_eq!(human_eta(Some(f64::INFINITY)), "?");
    }
}

//! Progress of a run on stderr. On a terminal: indicatif bars, one for the study (tasks done of
//! total, cached, failed, ETA) and one per running task (kind, point, simulated time t/t_end,
//! particle-steps/s). Otherwise (CI logs, pipes; indicatif would hide its bars there) plain
//! lines: one per finished simulation segment and per failure, and a status line at most every
//! few seconds for the rest, so logs stay readable for studies of thousands of tasks.

// Progress is what this module prints, on stderr.
#![allow(clippy::print_stderr)]

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How often plain mode prints a status line for tasks that get no line of their own.
const PLAIN_EVERY: Duration = Duration::from_secs(5);

/// The run's progress display, shared by the workers.
pub struct Progress {
    total: usize,
    started: Instant,
    bars: Option<(MultiProgress, ProgressBar)>,
    state: Mutex<State>,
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
}

fn style(template: &str) -> ProgressStyle {
    // The templates are constants; a bad one falls back to the default style, never a panic.
    ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar())
}

impl Progress {
    /// Bars when stderr is a terminal, plain lines otherwise.
    pub fn new(total: usize) -> Progress {
        let bars = std::io::stderr().is_terminal().then(|| {
            let mp = MultiProgress::with_draw_target(ProgressDrawTarget::stderr_with_hz(5));
            let main = mp.add(ProgressBar::new(total as u64));
            main.set_style(style(
                "{elapsed_precise} [{bar:30}] {pos}/{len} tasks {msg} (ETA {eta})",
            ));
            (mp, main)
        });
        Progress {
            total,
            started: Instant::now(),
            bars,
            state: Mutex::new(State::default()),
        }
    }

    /// A task starts.
    pub fn start(&self, label: &str) -> TaskProgress {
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
        if let Some(b) = task.bar {
            b.finish_and_clear();
        }
        if let Some((mp, main)) = &self.bars {
            main.set_position(finished as u64);
            main.set_message(format!("({} cached, {} failed)", s.cached, s.failed));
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
                "[{finished}/{}] {status} {} ({:.2} s; {} cached, {} failed, {:.0} s elapsed)",
                self.total,
                task.label,
                took.as_secs_f64(),
                s.cached,
                s.failed,
                self.started.elapsed().as_secs_f64()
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
        let Some(bar) = &self.bar else { return };
        // Redrawing is cheap, formatting every step is not: a few updates per second suffice.
        let Ok(mut last) = self.last.lock() else {
            return;
        };
        if last.elapsed() < Duration::from_millis(200) {
            return;
        }
        *last = Instant::now();
        bar.set_message(format!(
            "{}  t = {t:.3}/{t_end}  {:.3e} particle-steps/s",
            self.label, rate
        ));
    }
}

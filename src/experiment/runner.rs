//! The batch runner: trials of an experiment in parallel (rayon), each on its own random streams,
//! aggregated into an exact [`Accumulator`].
//!
//! Trial indices are cut into chunks of [`CHUNK_SIZE`] aligned to multiples of it (so shards of
//! whole chunks line up). Chunks run in waves of a few per worker, each chunk as tasks of
//! `TASK_SIZE` trials (so the workers end a wave together); each worker adds its chunks into
//! its own accumulator, kept for the whole batch (no allocation per trial once its sketches have
//! their buckets), and the accumulators merge exactly, so the result
//! does not depend on scheduling or on the number of threads. Trial CSV rows of a wave are written
//! in index order before the next wave starts, so nothing holds all trials in memory.

use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

use rayon::prelude::*;

use crate::as_built::{Belief, BuildError, Built};
use crate::draws::sampling::{self, Admitted, PoseBox, SamplingExhausted};
use crate::draws::streams;
pub use crate::draws::{machine_of_trial, machine_values_of_trial};
use crate::experiment::rows::{KeepOffsets, RowSink, TrialRow};
use crate::experiment::spec::{ExperimentSpec, PoseSource};
use crate::experiment::study::Study;
use crate::geometry::Pose;
use crate::localization::{Localizer, Observer, PoseError, TrialInput, TrialResult};
use crate::mechanism::Kinematics;
use crate::mechanisms::{Mechanism, Warm};
use crate::summary::map::{MapGeometry, MapMismatch, MapState};
use crate::summary::{Accumulator, TrialRange};

pub use crate::experiment::rows::CSV_HEADER;

/// Trials per chunk.
pub const CHUNK_SIZE: u64 = 1024;

/// Trials per task of a wave: each chunk is run as `CHUNK_SIZE / TASK_SIZE` tasks, so the workers
/// end a wave at most one task apart (about 0.6 ms of the default experiment's trials, where whole
/// chunks left one worker idle for up to a chunk, 10 ms, at every wave's end). The statistics do
/// not depend on it: the workers' accumulators merge exactly.
const TASK_SIZE: u64 = 64;

/// Why a batch stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The pose box gave no admissible pose within `max_draws` draws.
    #[error(
        "trial {trial}: {error}: the pose box (poses.*_half_width_*) or joint margin leaves too \
         little of the workspace"
    )]
    Sampling {
        /// Trial index.
        trial: u64,
        /// Details.
        error: SamplingExhausted,
    },
    /// An explicit case cannot define a trial (unreachable pose).
    #[error("trial {trial}: {error}")]
    Pose {
        /// Trial index.
        trial: u64,
        /// Details.
        error: PoseError,
    },
    /// The trial range is not inside the experiment.
    #[error(
        "trial range {}..{} is not within the experiment's {trials} trials",
        .range.start,
        .range.end
    )]
    Range {
        /// The range asked for.
        range: TrialRange,
        /// Trials in the experiment.
        trials: u64,
    },
    /// The row sink failed (writing the trial CSV).
    #[error("writing trial rows: {0}")]
    Io(std::io::Error),
    /// The run was cancelled (Ctrl-C); the accumulator covers `completed`.
    #[error("interrupted after trials {}..{}", .completed.start, .completed.end)]
    Cancelled {
        /// Trials completed, from the start of the range, in whole waves.
        completed: TrialRange,
        /// Their statistics.
        accumulator: Box<Accumulator>,
        /// Their map, when the experiment asks for one (`[map]`).
        map: Option<Box<MapState>>,
    },
    /// The thread pool could not be built.
    #[error("thread pool: {0}")]
    Threads(String),
    /// The summary could not be serialized (a broken invariant: every spec serializes).
    #[error("serializing the summary: {0}")]
    Json(#[from] serde_json::Error),
}

/// Everything a trial needs, resolved once per batch. Generic over the mechanism: the
/// experiment's own ([`TrialContext::new`]) or a user's [`Kinematics`]
/// ([`TrialContext::with_mechanism`]), monomorphized.
pub struct TrialContext<'a, M: Kinematics = Mechanism> {
    spec: &'a ExperimentSpec,
    /// The localizer of the experiment.
    pub localizer: Localizer<M>,
    home: Pose,
    /// Per case of an explicit list: its input, checked once.
    cases: Vec<Result<TrialInput<M::Warm>, PoseError>>,
    /// The machine of the explicit as-built values, built once (every trial's, unless a
    /// tolerance draws each trial's own).
    machine: Result<Built<M>, BuildError>,
    /// What the controller and the estimator believe (`[calibrated]`; `None`: the model).
    belief: Option<Result<Belief<M>, BuildError>>,
    /// The calibration study (`[calibration]`).
    study: Option<Study>,
}

/// A trial's input and the draws its poses cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialPoses<W = Warm> {
    /// The poses, their IK and the start's flags.
    pub input: TrialInput<W>,
    /// Rejected start draws.
    pub start_rejections: u64,
    /// Rejected desired draws.
    pub desired_rejections: u64,
}

impl<'a> TrialContext<'a> {
    /// Resolves an experiment on its own mechanism.
    pub fn new(spec: &'a ExperimentSpec) -> Self {
        // The box's centre as the spec states it (`(0, D, 0, 0, 0, 0)`), which the shipped
        // mechanisms' home equals to rounding.
        TrialContext::with_localizer(spec, spec.localizer(), spec.home_pose())
    }
}

impl<'a, M: Kinematics> TrialContext<'a, M> {
    /// Resolves an experiment on another mechanism (a user's own [`Kinematics`]): everything
    /// but the `[mechanism]` section is the experiment's (sensing, estimator, actuation, loop,
    /// poses around the mechanism's home, seeds), and every draw is the same as on the
    /// experiment's own mechanism up to the admissibility, which is `mechanism`'s.
    pub fn with_mechanism(spec: &'a ExperimentSpec, mechanism: M) -> Self {
        let home = mechanism.home_pose();
        TrialContext::with_localizer(spec, spec.localizer().with_mechanism(mechanism), home)
    }

    fn with_localizer(spec: &'a ExperimentSpec, localizer: Localizer<M>, home: Pose) -> Self {
        let m = &localizer.mechanism;
        let cases = match &spec.poses {
            PoseSource::Cases(c) => c
                .cases
                .iter()
                .map(|case| TrialInput::new(m, &Pose(case.start), &Pose(case.desired)))
                .collect(),
            PoseSource::Random(_) => Vec::new(),
        };
        let machine = localizer.machine::<streams::TrialRng>(None);
        let belief = spec.calibrated.as_ref().map(|c| c.values_on(m).belief(m));
        let study = Study::of(spec, &localizer, home);
        TrialContext {
            spec,
            home,
            localizer,
            cases,
            machine,
            belief,
            study,
        }
    }

    /// The input of trial `index`: drawn from its pose stream (the sampler's admissibility
    /// carried), or its case's (checked once per case).
    pub fn poses(&self, index: u64) -> Result<TrialPoses<M::Warm>, RunError> {
        let pose_error = |error| RunError::Pose {
            trial: index,
            error,
        };
        match &self.spec.poses {
            PoseSource::Random(r) => {
                let mut rng = streams::pose_rng(self.spec.seed, index);
                let m = &self.localizer.mechanism;
                let mut draw = |mm, deg, which| {
                    let bx = PoseBox {
                        half_width_mm: mm,
                        half_width_deg: deg,
                    };
                    let margin = r.joint_margin_mm;
                    sampling::draw_admissible(
                        &mut rng,
                        m,
                        &self.home,
                        &bx,
                        margin,
                        r.max_draws,
                        which,
                    )
                    .map_err(|error| RunError::Sampling {
                        trial: index,
                        error,
                    })
                };
                let s: Admitted<M::Warm> =
                    draw(r.start_half_width_mm, r.start_half_width_deg, "start")?;
                let d = draw(r.desired_half_width_mm, r.desired_half_width_deg, "desired")?;
                let input =
                    TrialInput::admitted(&s.pose, &s.admissibility, &d.pose, &d.admissibility)
                        .map_err(pose_error)?;
                Ok(TrialPoses {
                    input,
                    start_rejections: s.rejected,
                    desired_rejections: d.rejected,
                })
            }
            PoseSource::Cases(_) => {
                let input = self
                    .spec
                    .case_of_trial(index)
                    .and_then(|(case, _)| self.cases.get(case).copied())
                    .ok_or(RunError::Range {
                        range: TrialRange {
                            start: index,
                            end: index + 1,
                        },
                        trials: self.spec.trials(),
                    })?;
                Ok(TrialPoses {
                    input: input.map_err(pose_error)?,
                    start_rejections: 0,
                    desired_rejections: 0,
                })
            }
        }
    }

    /// Runs trial `index` into `acc` (through its observer), on the trial's own streams, telling
    /// `observer` everything too; returns its input and result. Every path that runs an experiment's trial
    /// (the batch, `trial --from-experiment`, the reproduction report) comes through here.
    pub fn run_trial<O: Observer + ?Sized>(
        &self,
        index: u64,
        acc: &mut Accumulator,
        observer: &mut O,
    ) -> Result<(TrialPoses<M::Warm>, TrialResult), RunError> {
        let poses = self.poses(index)?;
        let mut actuation = streams::actuation_rng(self.spec.seed, index);
        let mut sensing = streams::sensing_rng(self.spec.seed, index);
        let drawn;
        let machine = if self.localizer.as_built.draws() {
            drawn = machine_of_trial(&self.localizer, self.spec.seed, index);
            drawn.as_ref()
        } else {
            self.machine.as_ref()
        };
        // A belief that cannot be built on this mechanism (a user's own) leaves nothing to run.
        let (machine, belief) = match &self.belief {
            None => (machine, None),
            Some(Ok(b)) => (machine, Some(b)),
            Some(Err(e)) => (Err(e), None),
        };
        let result = self.localizer.trial_believing(
            machine,
            belief,
            &poses.input,
            &mut actuation,
            &mut sensing,
            &mut (acc.observer(), observer),
        );
        if let Some(study) = &self.study {
            let stats = acc.calibration.get_or_insert_with(Default::default);
            let input = (index, &poses.input);
            study.run(&self.localizer, input, machine, &result, stats);
        }
        acc.start_rejections += poses.start_rejections;
        acc.desired_rejections += poses.desired_rejections;
        Ok((poses, result))
    }
}

/// Options of a batch.
pub struct RunOptions<'a> {
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// Called from worker threads each time the trials completed pass a multiple of
    /// [`CHUNK_SIZE`] (and at the end of the range), with the number of trials since the last
    /// call: 1024, 1024, ..., then the rest.
    pub progress: Option<&'a (dyn Fn(u64) + Sync)>,
    /// Where each trial's row goes ([`TrialRow`], in index order): the trial CSV
    /// ([`crate::experiment::rows::CsvRows`]), kept trials, a front end's columns.
    pub rows: Option<&'a mut dyn RowSink>,
    /// Set to stop the batch at the next wave boundary.
    pub cancel: Option<&'a AtomicBool>,
}

/// A task's rows, kept until its wave is handed to the sink in index order.
struct TaskRows {
    /// Per trial: index, poses, result, and its offsets' range in `offsets`.
    rows: Vec<(u64, Pose, Pose, TrialResult, Range<usize>)>,
    offsets: Vec<[f64; 6]>,
}

/// The chunk indices `[first, end)` that a range touches (chunk `c` holds trials
/// `[c*CHUNK, (c+1)*CHUNK)`); `(0, 0)` for an empty range.
fn chunk_span(range: &Range<u64>) -> (u64, u64) {
    if range.start >= range.end {
        return (0, 0);
    }
    (range.start / CHUNK_SIZE, (range.end - 1) / CHUNK_SIZE + 1)
}

/// Chunk `c` of a range: `[max(start, c*CHUNK), min(end, (c+1)*CHUNK))`.
fn chunk(range: &Range<u64>, c: u64) -> Range<u64> {
    (c * CHUNK_SIZE).max(range.start)..(c + 1).saturating_mul(CHUNK_SIZE).min(range.end)
}

/// The next wave of a range into `out` (cleared first): up to `wave` chunks from chunk `*next`,
/// which advances past them. Computed from the indices alone, so memory does not depend on the
/// length of the range.
fn next_wave(range: &Range<u64>, next: &mut u64, end: u64, wave: u64, out: &mut Vec<Range<u64>>) {
    out.clear();
    let stop = next.saturating_add(wave).min(end);
    out.extend((*next..stop).map(|c| chunk(range, c)));
    *next = stop;
}

/// `chunks` cut into consecutive tasks of at most [`TASK_SIZE`] trials, in order, into `out`
/// (cleared first).
fn tasks_of(chunks: &[Range<u64>], out: &mut Vec<Range<u64>>) {
    out.clear();
    for c in chunks {
        let mut start = c.start;
        while start < c.end {
            let end = start.saturating_add(TASK_SIZE).min(c.end);
            out.push(start..end);
            start = end;
        }
    }
}

/// A batch's exact statistics: the accumulator, and the map when the experiment asks for one.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    /// The summary's state.
    pub acc: Accumulator,
    /// The map's state (`[map]`), each trial in the bin of its desired pose.
    pub map: Option<MapState>,
}

impl Batch {
    fn new(map: Option<MapGeometry>) -> Batch {
        Batch {
            acc: Accumulator::default(),
            map: map.map(MapState::new),
        }
    }

    /// Adds another batch's statistics (exact: order and grouping do not matter).
    ///
    /// # Errors
    /// When both have maps of different geometries (nothing is merged then).
    pub fn merge(&mut self, o: &Batch) -> Result<(), MapMismatch> {
        match (self.map.as_mut(), &o.map) {
            (Some(a), Some(b)) => a.merge(b)?,
            (None, Some(b)) => self.map = Some(b.clone()),
            _ => {}
        }
        self.acc.merge(&o.acc);
        Ok(())
    }
}

/// Runs trials `range` of `spec`: the accumulator alone (a `[map]` is not kept: see
/// [`run_batch`]).
pub fn run(
    spec: &ExperimentSpec,
    range: TrialRange,
    opts: RunOptions<'_>,
) -> Result<Accumulator, RunError> {
    run_in(&TrialContext::new(spec), range, opts, None).map(|b| b.acc)
}

/// Runs trials `range` of `spec` with the experiment's map (`[map]`, [`ExperimentSpec::map_geometry`])
/// when it asks for one: byte-identical at any thread count, and the maps of shards merge to
/// the map of one run.
pub fn run_batch(
    spec: &ExperimentSpec,
    range: TrialRange,
    opts: RunOptions<'_>,
) -> Result<Batch, RunError> {
    run_in(&TrialContext::new(spec), range, opts, spec.map_geometry())
}

/// Runs trials `range` of `spec` on `mechanism` (a user's own [`Kinematics`]), as
/// [`TrialContext::with_mechanism`] resolves it: the same chunks, streams and accumulators as
/// [`run`], so the result is byte-identical at any thread count and merges across shards.
pub fn run_with<M: Kinematics>(
    spec: &ExperimentSpec,
    mechanism: M,
    range: TrialRange,
    opts: RunOptions<'_>,
) -> Result<Accumulator, RunError> {
    run_in(
        &TrialContext::with_mechanism(spec, mechanism),
        range,
        opts,
        None,
    )
    .map(|b| b.acc)
}

/// Runs trials `range` of a resolved experiment.
fn run_in<M: Kinematics>(
    ctx: &TrialContext<'_, M>,
    range: TrialRange,
    opts: RunOptions<'_>,
    map: Option<MapGeometry>,
) -> Result<Batch, RunError> {
    let spec = ctx.spec;
    if range.end > spec.trials() || range.start > range.end {
        return Err(RunError::Range {
            range,
            trials: spec.trials(),
        });
    }
    let pool = pool(opts.threads)?;
    let span = range.start..range.end;
    let (mut next, end_chunk) = chunk_span(&span);
    let wave = 8 * pool.current_num_threads().max(1);
    let mut batch: Vec<Range<u64>> = Vec::with_capacity(wave);
    let mut tasks: Vec<Range<u64>> = Vec::with_capacity(wave * (CHUNK_SIZE / TASK_SIZE) as usize);
    // One accumulator per worker, reused across chunks: no allocation per trial once warm.
    let workers: Vec<Mutex<Batch>> = (0..pool.current_num_threads().max(1))
        .map(|_| Mutex::new(Batch::new(map)))
        .collect();
    let mut sink = opts.rows;
    if let Some(w) = sink.as_mut() {
        w.begin().map_err(RunError::Io)?;
    }
    let want = Want {
        rows: sink.is_some(),
        offsets: sink.as_ref().is_some_and(|s| s.offsets()),
    };
    let progress = Ticks {
        completed: AtomicU64::new(0),
        total: range.end - range.start,
        callback: opts.progress,
    };
    let mut done_until = range.start;
    while next < end_chunk {
        next_wave(&span, &mut next, end_chunk, wave as u64, &mut batch);
        if opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            let done = merge_workers(workers);
            return Err(RunError::Cancelled {
                completed: TrialRange {
                    start: range.start,
                    end: done_until,
                },
                accumulator: Box::new(done.acc),
                map: done.map.map(Box::new),
            });
        }
        tasks_of(&batch, &mut tasks);
        let rows: Vec<Result<TaskRows, RunError>> = pool.install(|| {
            tasks
                .par_iter()
                .map(|task| {
                    let worker = rayon::current_thread_index().unwrap_or(0) % workers.len();
                    let mut w = workers[worker].lock().unwrap_or_else(|p| p.into_inner());
                    let rows = run_task(ctx, task.clone(), &mut w, want)?;
                    progress.tick(task.end - task.start);
                    Ok(rows)
                })
                .collect()
        });
        for task in rows {
            deliver(task?, sink.as_mut())?;
        }
        done_until = batch.last().map_or(done_until, |c| c.end);
    }
    if let Some(w) = sink.as_mut() {
        w.finish().map_err(RunError::Io)?;
    }
    Ok(merge_workers(workers))
}

/// A pool of `threads` workers (0: all cores).
fn pool(threads: usize) -> Result<rayon::ThreadPool, RunError> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if threads > 0 {
        builder = builder.num_threads(threads);
    }
    builder
        .build()
        .map_err(|e| RunError::Threads(e.to_string()))
}

/// What the row sink asks of the trials: their rows, and each measurement's offsets.
#[derive(Clone, Copy)]
struct Want {
    rows: bool,
    offsets: bool,
}

/// The trials of one task into `batch` (each into its map's bin too), with their rows when the
/// sink wants them.
fn run_task<M: Kinematics>(
    ctx: &TrialContext<'_, M>,
    task: Range<u64>,
    batch: &mut Batch,
    want: Want,
) -> Result<TaskRows, RunError> {
    let mut rows = TaskRows {
        rows: Vec::new(),
        offsets: Vec::new(),
    };
    let acc = &mut batch.acc;
    for i in task {
        let from = rows.offsets.len();
        let (p, r) = if want.offsets {
            ctx.run_trial(i, acc, &mut KeepOffsets(&mut rows.offsets))?
        } else {
            ctx.run_trial(i, acc, &mut ())?
        };
        if let Some(m) = batch.map.as_mut() {
            m.record(&p.input.desired.0, &r);
        }
        if !want.rows {
            continue;
        }
        let to = rows.offsets.len();
        rows.rows
            .push((i, p.input.start, p.input.desired, r, from..to));
    }
    Ok(rows)
}

/// Hands a task's rows to the sink, in index order.
fn deliver(task: TaskRows, sink: Option<&mut &mut dyn RowSink>) -> Result<(), RunError> {
    let Some(w) = sink else {
        return Ok(());
    };
    for (index, start, desired, result, offsets) in task.rows {
        let row = TrialRow {
            index,
            start,
            desired,
            result,
            offsets: &task.offsets[offsets],
        };
        w.row(&row).map_err(RunError::Io)?;
    }
    Ok(())
}

/// The progress callback's chunk-sized steps: 1024, 1024, ..., then the rest, from workers.
struct Ticks<'a> {
    completed: AtomicU64,
    total: u64,
    callback: Option<&'a (dyn Fn(u64) + Sync)>,
}

impl Ticks<'_> {
    /// `n` more trials completed: calls back with the chunk steps they crossed, if any.
    fn tick(&self, n: u64) {
        let Some(cb) = self.callback else {
            return;
        };
        let step_of = |c: u64| {
            if c == self.total {
                c
            } else {
                c - c % CHUNK_SIZE
            }
        };
        let before = self.completed.fetch_add(n, Ordering::Relaxed);
        let step = step_of(before + n) - step_of(before);
        if step > 0 {
            cb(step);
        }
    }
}

fn merge_workers(workers: Vec<Mutex<Batch>>) -> Batch {
    let mut total = Batch::default();
    for w in workers {
        let w = w.into_inner().unwrap_or_else(|p| p.into_inner());
        total.acc.merge(&w.acc);
        match (total.map.as_mut(), w.map) {
            (None, map) => total.map = map,
            // The workers' maps share the experiment's geometry.
            (Some(a), Some(b)) => {
                let _ = a.merge(&b);
            }
            (Some(_), None) => {}
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every wave of `range`, `wave` chunks at a time.
    fn waves(range: Range<u64>, wave: u64) -> Vec<Vec<Range<u64>>> {
        let (mut next, end) = chunk_span(&range);
        let mut out = Vec::new();
        let mut batch = Vec::new();
        while next < end {
            next_wave(&range, &mut next, end, wave, &mut batch);
            out.push(batch.clone());
        }
        out
    }

    #[test]
    fn chunks_are_aligned() {
        assert!(waves(0..0, 4).is_empty());
        assert!(waves(5..5, 4).is_empty());
        assert_eq!(waves(0..10, 4), vec![vec![0..10]]);
        assert_eq!(
            waves(1000..2100, 8),
            vec![vec![1000..1024, 1024..2048, 2048..2100]]
        );
        assert_eq!(
            waves(1000..2100, 2),
            vec![vec![1000..1024, 1024..2048], vec![2048..2100]]
        );
        assert_eq!(waves(2048..3072, 8), vec![vec![2048..3072]]);
    }

    #[test]
    fn tasks_cover_the_wave_in_order() {
        let mut tasks = Vec::new();
        tasks_of(&[1000..1024, 1024..2048, 2048..2100], &mut tasks);
        assert_eq!(tasks.first(), Some(&(1000..1024)));
        assert_eq!(tasks[1], 1024..1088);
        assert_eq!(tasks.last(), Some(&(2048..2100)));
        assert_eq!(tasks.len(), 1 + 16 + 1);
        assert!(tasks.windows(2).all(|w| w[0].end == w[1].start));
        assert!(tasks
            .iter()
            .all(|t| t.end - t.start <= TASK_SIZE && t.start < t.end));
        tasks_of(&[], &mut tasks);
        assert!(tasks.is_empty());
    }

    #[test]
    fn waves_of_a_huge_range_are_computed_not_collected() {
        // 10^18 trials: the first and the last wave come out at once, each of `wave` chunks.
        let range = 0..1_000_000_000_000_000_000u64;
        let (mut next, end) = chunk_span(&range);
        assert_eq!(end, 1_000_000_000_000_000_000u64.div_ceil(CHUNK_SIZE));
        let mut batch = Vec::new();
        next_wave(&range, &mut next, end, 16, &mut batch);
        assert_eq!(batch.len(), 16);
        assert_eq!(batch[0], 0..1024);
        assert_eq!(next, 16);
        next = end - 3;
        next_wave(&range, &mut next, end, 16, &mut batch);
        assert_eq!(batch.len(), 3);
        assert_eq!(batch[2].end, range.end);
        assert_eq!(next, end);
        // The largest trial count a spec allows does not overflow.
        let max = crate::experiment::spec::MAX_TOML_INTEGER;
        let range = max - 5000..max;
        let w = waves(range.clone(), 2);
        assert_eq!(w.concat().first().map(|r| r.start), Some(range.start));
        assert_eq!(w.concat().last().map(|r| r.end), Some(max));
    }
}

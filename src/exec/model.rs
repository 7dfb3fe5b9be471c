//! `model ...` commands, and the stepping loops shared with Rhai's `cycle` and `solve`.

use super::spec::{at_least, command_at, At, OptionError};
use super::{fmt_vec, Cx, ErrorKind, ExecError, ExecResult, Model};
use crate::core::math::Shown;
use crate::core::{vec3, Condition, CoreError, Real, Timestep, World, MAX_THREADS};
use crate::lang::{Command, Span};
use std::cell::Cell;

thread_local! {
    /// True while a `cycle`/`solve` runs on this thread.
    static CYCLING: Cell<bool> = const { Cell::new(false) };
}

/// Marks a cycle in progress; cleared on drop (also when the cycle ends with an error).
struct CyclingGuard;

impl CyclingGuard {
    /// `None` when a cycle is already running on this thread: a callback (or another hook
    /// called between steps) that stepped again would nest cycles without end.
    fn enter() -> Option<CyclingGuard> {
        CYCLING.with(|c| {
            if c.replace(true) {
                None
            } else {
                Some(CyclingGuard)
            }
        })
    }
}

impl Drop for CyclingGuard {
    fn drop(&mut self) {
        CYCLING.with(|c| c.set(false));
    }
}

pub(super) fn new(_cmd: &Command, cx: &mut Cx) -> ExecResult {
    {
        let mut m = cx.model.borrow_mut();
        let threads = m.world.threads();
        let mut fresh = Model::new();
        fresh.world.continue_random_of(&m.world);
        if threads > 0 {
            // The pool is scratch: rebuild it with the same size (cannot fail: it worked before).
            let _ = fresh.world.set_threads(threads);
        }
        fresh.live = m.live.take();
        *m = fresh;
    }
    cx.host.model_cleared();
    Ok(())
}

pub(super) fn domain(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let ext = cmd.get("extent").expect("required");
    let e = ext.value.as_reals().unwrap_or_default();
    let conds: Vec<&str> = match cmd.get("condition").map(|a| &a.value) {
        Some(crate::lang::ArgValue::Words(w)) => w.clone(),
        _ => vec!["stop"],
    };
    let cond_span = cmd
        .get("condition")
        .map(|a| a.value_span)
        .unwrap_or(cmd.span);
    let to_cond = |w: &str| match w {
        "destroy" => Condition::Destroy,
        "periodic" => Condition::Periodic,
        _ => Condition::Stop,
    };
    let condition = match conds.len() {
        1 => [to_cond(conds[0]); 3],
        3 => [to_cond(conds[0]), to_cond(conds[1]), to_cond(conds[2])],
        n => {
            return Err(cx.err(
                cond_span,
                format!("`condition` takes one value (all axes) or three (x y z), got {n}"),
            ))
        }
    };
    let mut m = cx.model.borrow_mut();
    m.world
        .set_domain(vec3(e[0], e[2], e[4]), vec3(e[1], e[3], e[5]), condition)
        .map_err(|err| cx.core(ext.value_span, err))
}

pub(super) fn seed(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let a = cmd.get("seed").expect("required");
    let n = a.value.as_int().unwrap_or(0);
    if n < 0 {
        return Err(cx.err(a.value_span, format!("the seed must be >= 0, got {n}")));
    }
    cx.model.borrow_mut().world.set_seed(n as u64);
    Ok(())
}

pub(super) fn gravity(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let a = cmd.get("gravity").expect("required");
    let g = a.value.as_vec3().unwrap_or([0.0; 3]);
    let r = cx
        .model
        .borrow_mut()
        .world
        .set_gravity(vec3(g[0], g[1], g[2]));
    r.map_err(|e| cx.core(a.value_span, e))
}

pub(super) fn timestep(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let (t, span) = if let Some(a) = cmd.get("fix") {
        (
            Timestep::Fixed(a.value.as_real().unwrap_or(0.0)),
            a.value_span,
        )
    } else {
        let a = cmd.get("auto").expect("exactly one");
        let s = a.get("safety");
        let safety = match s.and_then(|s| s.value.as_real()) {
            Some(v) => v,
            None => super::registry_default(cmd, &["auto", "safety"], cx)?,
        };
        let interval = super::registry_default(cmd, &["auto", "interval"], cx)? as u64;
        let interval = super::int_arg_at_least(a.get("interval"), "interval", 1, interval, cx)?;
        let span = s.map(|s| s.value_span).unwrap_or(a.span);
        (Timestep::Auto { safety, interval }, span)
    };
    let r = cx.model.borrow_mut().world.set_timestep(t);
    r.map_err(|e| cx.core(span, e))
}

pub(super) fn damping(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let local = cmd.get("local");
    let viscous = cmd.get("viscous");
    if let Some(a) = local {
        let v = a.value.as_real().unwrap_or(0.0);
        if !(v.is_finite() && (0.0..1.0).contains(&v)) {
            return Err(cx.err(
                a.value_span,
                format!("local damping must satisfy 0 <= alpha < 1, got {v}"),
            ));
        }
    }
    if let Some(a) = viscous {
        let v = a.value.as_real().unwrap_or(0.0);
        if !(v.is_finite() && v >= 0.0) {
            return Err(cx.err(
                a.value_span,
                format!("viscous damping must be >= 0, got {v}"),
            ));
        }
    }
    let mut m = cx.model.borrow_mut();
    if let Some(a) = local {
        let v = a.value.as_real().unwrap_or(0.0);
        for i in 0..m.world.balls().len() {
            m.world
                .set_local_damping(i, v)
                .map_err(|e| cx.core(a.value_span, e))?;
        }
    }
    if let Some(a) = viscous {
        let v = a.value.as_real().unwrap_or(0.0);
        m.world
            .set_viscous_damping(v)
            .map_err(|e| cx.core(a.value_span, e))?;
    }
    Ok(())
}

fn check_cycle_ready(world: &World, cx: &Cx, span: Span) -> ExecResult {
    if let Some(i) = world
        .balls()
        .mass
        .iter()
        .position(|m| !(m.is_finite() && *m > 0.0))
    {
        return Err(cx.err(
            span,
            format!(
                "ball {} has no mass: give it a density > 0",
                world.balls().id[i]
            ),
        ));
    }
    Ok(())
}

/// Takes up to `n` steps, calling the model's per-step hook and the host's callbacks after
/// each, zeroing velocities every `calm` steps (0: never), and stopping early when
/// `stop(world)` says so after a step. Returns the steps taken.
///
/// Stops at a step boundary with an error on Ctrl-C (kind [`ErrorKind::Interrupted`]), a step
/// the core refuses (the model is as before that step), or a callback error; the steps taken
/// before are kept. `span` positions those errors in `cx.script`.
pub fn cycle_steps(
    cx: &mut Cx,
    n: u64,
    calm: u64,
    span: Span,
    stop: impl FnMut(&World) -> bool,
) -> ExecResult<u64> {
    cycle_steps_shown(cx, n, calm, span, "cycle", stop)
}

/// Most steps of a `cycle` taken as one batch (the progress display moves between batches).
const BATCH_STEPS: u64 = 100;

/// [`cycle_steps`] with a progress bar (or periodic line) labelled `label`; a `solve` shows the
/// unbalanced ratio and no ETA.
fn cycle_steps_shown(
    cx: &mut Cx,
    n: u64,
    calm: u64,
    span: Span,
    label: &str,
    mut stop: impl FnMut(&World) -> bool,
) -> ExecResult<u64> {
    let Some(_cycling) = CyclingGuard::enter() else {
        let inside = match cx.host.running_hook() {
            Some(name) => format!("callback `{name}`"),
            None => "a between-steps hook".to_string(),
        };
        return Err(cx.err(
            span,
            format!(
                "`{label}` inside {inside}: a callback runs between two steps of a cycle and cannot step the model \
                 itself (`cycle`, `solve`, `model cycle`, `model solve`); set a global in the callback and cycle \
                 after the running cycle returns"
            ),
        ));
    };
    check_cycle_ready(&cx.model.borrow().world, cx, span)?;
    // The live view's cost is counted against the stepping thread's time in cycles.
    let _view_clock = cx.model.borrow().live.as_ref().map(|l| l.cycle_clock());
    let solving = label == "solve";
    let mut progress =
        crate::io::progress::Progress::new(label, if solving { None } else { Some(n) }, "steps");
    let mut taken = 0;
    while taken < n {
        // Steps that no hook, output or calm is due in run as one batch on the world's
        // threads: a lone step hands over to them and back (about 14 % of a step at one thread).
        if !solving {
            if let Some(probe) = cx.host.interrupt_probe() {
                let (quiet, step) = {
                    let m = cx.model.borrow();
                    let step = m.world.step_count();
                    let calm_quiet = if calm > 0 {
                        super::quiet_until_multiple(taken, calm)
                    } else {
                        u64::MAX
                    };
                    let output_quiet = super::output::quiet_steps(&m, step);
                    (
                        cx.host
                            .quiet_steps(step)
                            .min(output_quiet)
                            .min(calm_quiet)
                            .min(n - taken - 1)
                            .min(BATCH_STEPS),
                        step,
                    )
                };
                if quiet > 0 && !probe.hit_at(step) {
                    let mut m = cx.model.borrow_mut();
                    let before = m.world.step_count();
                    let r = m.world.cycle(quiet, move |w| probe.hit_at(w.step_count()));
                    taken += m.world.step_count() - before;
                    drop(m);
                    super::output::live_tick(cx.model, false, true);
                    if let Err(e) = r {
                        super::output::live_tick(cx.model, true, false);
                        return Err(step_error(cx, span, e, taken));
                    }
                    progress.set_with(taken, String::new);
                    continue;
                }
            }
        }
        if cx.host.interrupted() {
            super::output::live_tick(cx.model, true, false);
            let step = cx.model.borrow().world.step_count();
            return Err(ExecError::new(
                ErrorKind::Interrupted,
                cx.script.error(
                    span,
                    format!(
                        "{} at step {step} after {taken} of {n} steps; the model is intact",
                        cx.host.interrupt_cause()
                    ),
                ),
            ));
        }
        let step = {
            let mut m = cx.model.borrow_mut();
            if let Err(e) = m.world.step() {
                drop(m);
                return Err(step_error(cx, span, e, taken));
            }
            if calm > 0 && (taken + 1) % calm == 0 {
                let mut b = m.world.balls_mut();
                b.vel_mut()
                    .iter_mut()
                    .for_each(|v| *v = vec3(0.0, 0.0, 0.0));
                b.spin_mut()
                    .iter_mut()
                    .for_each(|v| *v = vec3(0.0, 0.0, 0.0));
            }
            m.world.step_count()
        };
        taken += 1;
        cx.host.between_steps(cx.model, step)?;
        super::output::after_step(cx, span)?;
        super::output::live_tick(cx.model, false, true);
        progress.set_with(taken, || {
            if solving {
                format!("ratio {:.3e}", cx.model.borrow().world.unbalanced_ratio())
            } else {
                String::new()
            }
        });
        if stop(&cx.model.borrow().world) {
            break;
        }
    }
    progress.finish();
    super::output::live_tick(cx.model, true, false);
    Ok(taken)
}

fn step_error(cx: &Cx, span: Span, e: CoreError, taken: u64) -> ExecError {
    cx.core(span, e).note(format!(
        "{taken} steps were taken before; the refused step was not"
    ))
}

pub(super) fn cycle(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let a = cmd.get("steps").expect("required");
    let n = a.value.as_int().unwrap_or(0);
    if n < 0 {
        return Err(cx.err(
            a.value_span,
            format!("the number of steps must be >= 0, got {n}"),
        ));
    }
    let calm = super::int_at_least(cmd, "calm", 0, cx)?;
    cycle_steps(cx, n as u64, calm, cmd.span, |_| false)?;
    Ok(())
}

/// What `model solve` (and Rhai's `solve`) aims for.
#[derive(Clone, Debug)]
pub struct SolveSpec {
    /// Mean unbalanced-force ratio to reach.
    pub ratio: Option<Real>,
    /// Relative servo tolerance every active servo must reach.
    pub servo: Option<Real>,
    /// Most steps.
    pub cycles: u64,
    /// Most model time, s (from the start of the solve).
    pub time: Option<Real>,
}

impl Default for SolveSpec {
    fn default() -> Self {
        SolveSpec {
            ratio: None,
            servo: None,
            cycles: 1_000_000,
            time: None,
        }
    }
}

/// How a solve ended.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveOutcome {
    /// Steps taken.
    pub steps: u64,
    /// True when the criteria were met (false: a limit stopped it).
    pub converged: bool,
    /// Unbalanced ratio at the end.
    pub ratio: Real,
    /// Largest relative servo error at the end (0 without servos).
    pub servo_error: Real,
}

/// Largest relative error |measured - target| / target over the active servos (0 without).
pub fn servo_error(w: &World) -> Real {
    w.servo_error().unwrap_or(0.0)
}

/// Cycles until the criteria of `spec` hold together or a limit is reached.
pub fn solve(cx: &mut Cx, spec: &SolveSpec, span: Span) -> ExecResult<SolveOutcome> {
    let criteria = crate::core::SolveCriteria {
        ratio: spec.ratio,
        servo: spec.servo,
        cycles: Some(spec.cycles),
        time: spec.time,
    };
    let t0 = cx.model.borrow().world.time();
    let met = |w: &World| criteria.met(w);
    let wants_ratio = spec.ratio.is_some() || spec.servo.is_none();
    let mut converged = false;
    let mut stopped = false;
    let mut steps = 0;
    // The first step alone, to warn at once when no contact carries a force (the ratio is
    // then infinite); the rest continue the same sequence of steps.
    for (k, limit) in [(0, spec.cycles.min(1)), (1, spec.cycles.saturating_sub(1))] {
        if stopped || limit == 0 {
            break;
        }
        let (converged, stopped) = (&mut converged, &mut stopped);
        steps += cycle_steps_shown(cx, limit, 0, span, "solve", |w| {
            if met(w) {
                *converged = true;
            }
            *stopped = *converged || spec.time.is_some_and(|t| w.time() - t0 >= t);
            *stopped
        })?;
        if k == 0
            && !*stopped
            && wants_ratio
            && cx.model.borrow().world.unbalanced_ratio().is_infinite()
        {
            cx.print(
                "warning: solve: no contact carries a force (unbalanced ratio inf): the ratio criterion cannot \
                 be met until balls touch",
            );
        }
    }
    let w = &cx.model.borrow().world;
    Ok(SolveOutcome {
        steps,
        converged,
        ratio: w.unbalanced_ratio(),
        servo_error: servo_error(w),
    })
}

impl SolveSpec {
    /// Refuses a criterion that is not finite and > 0, and `servo` with nothing
    /// servo-controlled in `w`.
    pub fn check(&self, w: &World) -> Result<(), OptionError> {
        for (key, v) in [
            ("ratio", self.ratio),
            ("servo", self.servo),
            ("time", self.time),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(OptionError::new(
                        key,
                        format!("`{key}` must be > 0, got {v}"),
                    ));
                }
            }
        }
        if self.servo.is_some()
            && !w.walls().iter().any(|w| w.servo.is_some())
            && w.rigid().is_empty()
        {
            return Err(OptionError::new(
                "servo",
                "`servo` was given but no wall is servo-controlled and no rigid group exists (see `wall servo`, `ball servo`)",
            ));
        }
        Ok(())
    }
}

/// [`solve`] after [`SolveSpec::check`], as `model solve` and Rhai `solve` run it.
pub fn solve_run(cx: &mut Cx, spec: &SolveSpec, at: At) -> ExecResult<SolveOutcome> {
    let r = spec.check(&cx.model.borrow().world);
    r.map_err(|e| cx.refused(at, e))?;
    solve(cx, spec, at(""))
}

pub(super) fn solve_cmd(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let spec = SolveSpec {
        ratio: cmd.real("ratio"),
        servo: cmd.real("servo"),
        time: cmd.real("time"),
        cycles: match cmd.get("cycles") {
            Some(a) => at_least("cycles", a.value.as_int().unwrap_or(0), 1)
                .map_err(|e| cx.refused(&command_at(cmd), e))?,
            None => SolveSpec::default().cycles,
        },
    };
    let out = solve_run(cx, &spec, &command_at(cmd))?;
    let mut values = format!("unbalanced ratio {:.3e}", out.ratio);
    if spec.servo.is_some() {
        values.push_str(&format!(", servo error {:.3e}", out.servo_error));
    }
    if !out.converged {
        return Err(cx
            .err(
                cmd.span,
                format!(
                    "solve: stopped at a limit after {} steps, criteria not met ({values})",
                    out.steps
                ),
            )
            .note(format!("the {} steps taken are kept", out.steps)));
    }
    cx.print(format!(
        "solve: criteria met after {} steps ({values})",
        out.steps
    ));
    Ok(())
}

pub(super) fn threads(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let a = cmd.get("threads").expect("required");
    let n = a.value.as_int().unwrap_or(0);
    let Ok(n) = usize::try_from(n) else {
        return Err(cx.err(
            a.value_span,
            format!("invalid threads: expected 0 (all cores) to {MAX_THREADS}, got {n}"),
        ));
    };
    let r = cx.model.borrow_mut().world.set_threads(n);
    r.map_err(|e| cx.core(a.value_span, e))
}

/// The `model list` summary.
pub fn summary(w: &World) -> String {
    let law = w.law().name();
    let ts = match w.timestep() {
        Timestep::Auto {
            safety,
            interval: 1,
        } => format!("auto (safety {safety})"),
        Timestep::Auto { safety, interval } => {
            format!("auto (safety {safety}, re-evaluated every {interval} steps)")
        }
        Timestep::Fixed(dt) => format!("fixed {dt:.6e} s"),
    };
    let domain = if w.domain().bounded {
        let c = |c: Condition| match c {
            Condition::Open => "open",
            Condition::Destroy => "destroy",
            Condition::Periodic => "periodic",
            Condition::Stop => "stop",
        };
        format!(
            "[{}, {}] x [{}, {}] x [{}, {}] m, conditions {} {} {}",
            Shown(w.domain().lo.x),
            Shown(w.domain().hi.x),
            Shown(w.domain().lo.y),
            Shown(w.domain().hi.y),
            Shown(w.domain().lo.z),
            Shown(w.domain().hi.z),
            c(w.domain().condition[0]),
            c(w.domain().condition[1]),
            c(w.domain().condition[2])
        )
    } else {
        "unbounded".to_string()
    };
    let threads = if w.threads() == 0 {
        "all cores".to_string()
    } else {
        w.threads().to_string()
    };
    format!(
        "balls      {}\nwalls      {}\ncontacts   {}\nproduced   {}\ntime       {:.6e} s\nstep       {}\n\
         timestep   {:.6e} s, {}\nlaw        {}\ngravity    {} m/s^2\ndomain     {}\n\
         kinetic    {:.6e} J\nunbalanced {:.6e}\nseed       {}\nthreads    {}",
        w.balls().len(),
        w.walls().len(),
        w.contacts().len(),
        w.produced(),
        Shown(w.time()),
        w.step_count(),
        Shown(w.dt()),
        ts,
        law,
        fmt_vec(&w.gravity()),
        domain,
        Shown(w.kinetic_energy()),
        Shown(w.unbalanced_ratio()),
        w.seed(),
        threads
    )
}

pub(super) fn list(_cmd: &Command, cx: &mut Cx) -> ExecResult {
    let s = summary(&cx.model.borrow().world);
    cx.print(s);
    Ok(())
}

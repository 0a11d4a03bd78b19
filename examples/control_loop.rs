//! The recipe for embedding flexjoint in a real-time control loop: a 1 kHz loop on the Panda
//! arm with elastic drives that regulates with the PD with gravity cancellation (19–21) of
//! 000_daacad520e10b47d.txt, switches at run time to feedback linearization (001 slides,
//! "Feedback linearization") to track a rest-to-rest motion, and measures what a real-time
//! user asks for:
//!
//! * **zero heap allocations per tick** — a counting global allocator, asserted;
//! * **in-loop latency** of the law (p50, p99, p99.9, max) and the wake-up lateness against
//!   absolute deadlines;
//! * **deadline misses** — ticks whose work ended after the next tick's deadline;
//! * **a clean switch** — the torque the new law sends at the switch equals what a fresh
//!   instance of that law computes from the same measurement (no stale internal state from
//!   the warm-up or the switch), so the jump in τ is only what the laws themselves differ by
//!   (reported beside it).
//!
//! The "robot" is flex-sim's elastic plant stepped between ticks with the torque the loop
//! sent (`Sim::step_with_input`, push-style); on hardware that is the motor driver and the
//! sensors. The loop sleeps to **absolute** deadlines (`t₀ + k·T`), so lateness does not
//! accumulate.
//!
//! ```text
//! cargo run --release --example control_loop              # 5 s (5,000 ticks)
//! cargo run --release --example control_loop -- 60        # 60 s
//! ```
//!
//! CI runs it (debug-ish profile, 5 s) for the allocation and switch assertions; the latency
//! figures of the README come from the release build.
#![allow(unsafe_code)] // the counting allocator below

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use flexjoint::control::{
    CancellingPd, Command, ElasticDrives, ElasticLaw, ElasticState, FeedbackLinearization, FlGains,
    PdGains, ReferenceSample, RestToRest, Trajectory,
};
use flexjoint::dynamics::{Data, gravity, samples};
use flexjoint::sim::{ControlMode, ElasticPlant, HeldInput, Sim};

/// Counts every allocation and reallocation of the process.
struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
// SAFETY: forwards every call to `System` unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(p, l, n) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

/// The `p`-quantile (0..=1) of sorted `v`, nearest rank.
fn quantile(v: &[f64], p: f64) -> f64 {
    let i = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len().max(1)) - 1;
    v.get(i).copied().unwrap_or(f64::NAN)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seconds: f64 = match std::env::args().nth(1) {
        Some(s) => s.parse()?,
        None => 5.0,
    };
    let period = Duration::from_millis(1); // 1 kHz
    let dt = period.as_secs_f64();
    let ticks = (seconds / dt).round() as usize;
    let switch_tick = ticks / 5; // regulate for the first fifth, then track

    // ---- set-up: everything that allocates happens here, before the loop ----
    let model = samples::panda_arm()?; // 7 joints, fingers locked
    let n = model.nv();
    let drives = ElasticDrives::builder(n)
        .motor_inertia(0.5)
        .stiffness(5000.0)
        .build()?;
    let home = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];
    let goal = [0.3, 0.0, -0.2, -1.6, 0.1, 2.0, 0.5];
    let gains = PdGains::uniform(n, 400.0, 40.0)?;
    let fl_gains = FlGains::from_pole(n, 20.0)?;
    let pd = CancellingPd::new(&model, &drives, &gains, &home)?;
    let fl = FeedbackLinearization::new(&model, &drives, &fl_gains)?;
    let mut laws: [Box<dyn ElasticLaw + Send>; 2] = [Box::new(pd), Box::new(fl)];
    let t_switch = switch_tick as f64 * dt;
    let motion = RestToRest::starting_at(&home, &goal, t_switch, (seconds - t_switch).min(2.0))?;
    let mut sample = ReferenceSample::new(n);
    let mut tau = vec![0.0; n];

    // The robot, at rest at home with the springs loaded by gravity (θ = q + K⁻¹g(q)).
    let mut data = Data::new(&model);
    let g = gravity(&model, &mut data, &home)?;
    let theta: Vec<f64> = home
        .iter()
        .zip(g.iter())
        .zip(drives.stiffness().iter())
        .map(|((q, g), k)| q + g / k)
        .collect();
    let x0 = [home.to_vec(), theta, vec![0.0; n], vec![0.0; n]].concat();
    let plant = ElasticPlant::new(&model, &drives)?;
    let mut robot = Sim::new(plant, HeldInput::new(n), &x0, 1e-4, ControlMode::Continuous)?;
    let mut measured = vec![0.0; 4 * n]; // the application's sensor buffer

    // Warm-up (pre-faulting): call every law once at the initial state, so that its buffers
    // are touched before the loop (first-touch page faults are a latency spike, not an
    // allocation). The switch check below makes sure this leaves no state behind.
    measured.copy_from_slice(robot.state());
    motion.sample_into(0.0, &mut sample)?;
    for law in laws.iter_mut() {
        let cmd = Command::at(0.0).with_reference(sample.view());
        law.compute_into(&ElasticState::from_flat(&measured, n)?, &cmd, &mut tau)?;
        law.reset();
    }

    let mut law_us = Vec::with_capacity(ticks);
    let mut late_us = Vec::with_capacity(ticks);
    let mut misses = 0usize;
    let mut at_switch = vec![0.0; 4 * n]; // the measurement at the switch
    let mut sent_before = vec![0.0; n];
    let mut sent_after = vec![0.0; n];
    let mut allocations_in_loop = 0usize;

    // ---- the loop ----
    let start = Instant::now();
    for tick in 0..ticks {
        let deadline = start + period * tick as u32;
        if let Some(wait) = deadline.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let woke = Instant::now();
        let before = ALLOCATIONS.load(Ordering::Relaxed);

        // Read the sensors.
        measured.copy_from_slice(robot.state());
        let state = ElasticState::from_flat(&measured, n)?;
        let t = tick as f64 * dt;
        let [regulate, track] = &mut laws;
        let law = if tick < switch_tick { regulate } else { track };
        motion.sample_into(t, &mut sample)?;
        let cmd = Command::at(t).with_reference(sample.view());
        if tick == switch_tick {
            at_switch.copy_from_slice(&measured);
            sent_before.copy_from_slice(&tau);
        }
        let t0 = Instant::now();
        law.compute_into(&state, &cmd, &mut tau)?; // allocation-free
        let t1 = Instant::now();
        if tick == switch_tick {
            sent_after.copy_from_slice(&tau);
        }

        // Send the torque; the robot moves for one period (10 RK4 steps of 0.1 ms).
        for _ in 0..10 {
            robot.step_with_input(&tau)?;
        }
        allocations_in_loop += ALLOCATIONS.load(Ordering::Relaxed) - before;
        law_us.push((t1 - t0).as_secs_f64() * 1e6);
        late_us.push((woke - deadline).as_secs_f64() * 1e6);
        if Instant::now() > deadline + period {
            misses += 1;
        }
    }
    let wall = start.elapsed().as_secs_f64();

    // ---- checks and figures ----
    assert_eq!(
        allocations_in_loop, 0,
        "the loop allocated {allocations_in_loop} times"
    );
    if ticks <= switch_tick {
        return Err("the run is too short to reach the switch".into());
    }
    // A fresh FL law, given the same measurement and command, sends the same torque: the
    // switch (and the warm-up) carries no stale state into the new law.
    let state = ElasticState::from_flat(&at_switch, n)?;
    motion.sample_into(t_switch, &mut sample)?;
    let cmd = Command::at(t_switch).with_reference(sample.view());
    let mut fresh_tau = vec![0.0; n];
    FeedbackLinearization::new(&model, &drives, &fl_gains)?.compute_into(
        &state,
        &cmd,
        &mut fresh_tau,
    )?;
    // What the old law would have sent at the same measurement.
    let mut old_at_switch = vec![0.0; n];
    CancellingPd::new(&model, &drives, &gains, &home)?.compute_into(
        &state,
        &cmd,
        &mut old_at_switch,
    )?;
    let stale = max_abs_diff(&sent_after, &fresh_tau);
    assert!(
        stale <= 1e-9 * (1.0 + fresh_tau.iter().fold(0.0f64, |m, v| m.max(v.abs()))),
        "the law switch sent {stale:e} N·m away from a fresh law's torque"
    );
    let jump = max_abs_diff(&sent_after, &sent_before);
    // The jump is the laws' own difference at the switching measurement plus the old law's
    // change over the last tick (the robot moved); nothing else enters, by the check above.
    let laws_differ = max_abs_diff(&sent_after, &old_at_switch);
    let final_error = max_abs_diff(ElasticState::from_flat(robot.state(), n)?.q, &goal);

    law_us.sort_by(f64::total_cmp);
    late_us.sort_by(f64::total_cmp);
    println!(
        "control_loop: {ticks} ticks at 1 kHz in {wall:.2} s wall, 0 allocations in the loop, \
         {misses} deadline misses"
    );
    println!(
        "  law ({} then {}): p50 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us",
        laws.first().map_or("", |l| l.kind()),
        laws.last().map_or("", |l| l.kind()),
        quantile(&law_us, 0.5),
        quantile(&law_us, 0.99),
        quantile(&law_us, 0.999),
        quantile(&law_us, 1.0)
    );
    println!(
        "  wake-up lateness: p50 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us",
        quantile(&late_us, 0.5),
        quantile(&late_us, 0.99),
        quantile(&late_us, 0.999),
        quantile(&late_us, 1.0)
    );
    println!(
        "  switch at t = {t_switch} s: jump in tau {jump:.3e} N·m (laws differ by \
         {laws_differ:.3e} at that state), final error {final_error:.2e} rad"
    );
    assert!(final_error < 1e-2, "the arm did not reach the goal");
    Ok(())
}

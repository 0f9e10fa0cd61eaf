//! Wall time per stage of the step (`grainbox run --profile-stages`, or
//! [`crate::sim::Simulation::profile_stages`]): where a step's time goes,
//! per [`SimSet`], measured in the real schedule on the real workload.
//!
//! A marker system runs before each stage and one after the last; each
//! marker charges the time since the previous one to the stage that was
//! running. A stage's time therefore includes the commands applied at its
//! end (spawns and despawns of `Detect`) and its fork-joins. The markers
//! cost a few tenths of a µs each, so they are off unless asked for.
use std::time::Instant;

use bevy_ecs::prelude::*;

use crate::core::SimSet;

const STAGES: usize = SimSet::ALL.len();

/// Accumulated wall time per stage since the timers were added. The first
/// step timed is kept apart (`first_step`): it usually builds the Verlet
/// list and spawns every contact, which would blur a short run's means.
#[derive(Resource, Debug, Clone, Default)]
pub struct StageTimes {
    /// Seconds per stage over the steps after the first, in the order of
    /// [`SimSet::ALL`].
    pub seconds: [f64; STAGES],
    /// Steps in `seconds`.
    pub steps: u64,
    /// Seconds per stage of the first step timed.
    pub first_step: [f64; STAGES],
    first_done: bool,
    last: Option<Instant>,
    /// The stage running since `last` (`STAGES`: none).
    running: usize,
}

impl StageTimes {
    /// Charge the time since the last mark to the running stage, then
    /// start stage `next` (`STAGES` after the last stage).
    fn mark(&mut self, next: usize) {
        let now = Instant::now();
        if let Some(last) = self.last
            && self.running < STAGES
        {
            let dt = now.duration_since(last).as_secs_f64();
            if self.first_done {
                self.seconds[self.running] += dt;
            } else {
                self.first_step[self.running] += dt;
            }
        }
        if next == STAGES {
            if self.first_done {
                self.steps += 1;
            }
            self.first_done = true;
        }
        self.last = Some(now);
        self.running = next;
    }

    /// Mean µs per step of each stage, with the stage's name.
    pub fn micros_per_step(&self) -> Vec<(&'static str, f64)> {
        let steps = self.steps.max(1) as f64;
        SimSet::ALL
            .iter()
            .zip(&self.seconds)
            .map(|(s, t)| (s.name(), 1e6 * t / steps))
            .collect()
    }

    /// `{"steps": n, "us_per_step": {"Control": …, …}, "first_step_us": {…}}`
    /// for summary.json.
    pub fn to_json(&self) -> serde_json::Value {
        let per: serde_json::Map<String, serde_json::Value> = self
            .micros_per_step()
            .into_iter()
            .map(|(name, us)| (name.to_string(), serde_json::json!(us)))
            .collect();
        let first: serde_json::Map<String, serde_json::Value> = SimSet::ALL
            .iter()
            .zip(&self.first_step)
            .map(|(s, t)| (s.name().to_string(), serde_json::json!(1e6 * t)))
            .collect();
        serde_json::json!({"steps": self.steps, "us_per_step": per, "first_step_us": first})
    }
}

/// Add the marker systems (one before each stage, one after the last) and
/// the [`StageTimes`] resource.
pub fn add_stage_timers(schedule: &mut Schedule, world: &mut World) {
    world.insert_resource(StageTimes {
        running: STAGES,
        ..Default::default()
    });
    for (i, &stage) in SimSet::ALL.iter().enumerate() {
        let mark = move |mut t: ResMut<StageTimes>| t.mark(i);
        match i.checked_sub(1) {
            None => schedule.add_systems(mark.before(stage)),
            Some(prev) => schedule.add_systems(mark.after(SimSet::ALL[prev]).before(stage)),
        };
    }
    let last = SimSet::ALL[STAGES - 1];
    schedule.add_systems((move |mut t: ResMut<StageTimes>| t.mark(STAGES)).after(last));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stage that sleeps is charged its sleep, and only that stage.
    #[test]
    fn charges_the_running_stage() {
        let mut world = World::new();
        let mut schedule = crate::core::stage_graph(crate::core::Executor::SingleThreaded);
        schedule.add_systems(
            (|| std::thread::sleep(std::time::Duration::from_millis(20))).in_set(SimSet::Damping),
        );
        add_stage_timers(&mut schedule, &mut world);
        for _ in 0..4 {
            schedule.run(&mut world);
        }
        let t = world.resource::<StageTimes>();
        assert_eq!(t.steps, 3, "the first of 4 steps is kept apart");
        assert!(t.first_step[SimSet::Damping as usize] >= 0.02);
        let per = t.micros_per_step();
        let damping = per.iter().find(|x| x.0 == "Damping").unwrap().1;
        assert!(damping >= 20_000.0, "Damping charged {damping} µs");
        for (name, us) in &per {
            if *name != "Damping" {
                assert!(*us < 5_000.0, "{name} charged {us} µs");
            }
        }
    }
}

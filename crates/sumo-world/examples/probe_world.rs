use sumo_world::{Error, SumoSection, SumoWorld, SumoWorldSetup, with_thread_session};
use traffic::config::TrafficConfig;
use traffic::sim::{EgoCommand, Sim};

fn main() -> Result<(), Error> {
    let args: Vec<String> = std::env::args().collect();
    let c: f64 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(1.0);
    let seeds: u64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(5);
    let verbose = args.iter().any(|a| a == "-v");
    let mut tc = TrafficConfig::default();
    tc.scenario.trailing.ttm_offset_min = 1.0;
    tc.scenario.trailing.ttm_offset_max = 3.0;
    let sumo = SumoSection::default();
    let setup = SumoWorldSetup::new(&tc, &sumo)?;
    let t0 = std::time::Instant::now();
    let first: u64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(0);
    for seed in first..first + seeds {
        with_thread_session(setup.work_dir(), |session| -> Result<(), Error> {
            let mut w = SumoWorld::new(session, &setup, c, seed)?;
            while !w.is_done() {
                let s = *w.snapshot();
                if verbose {
                    println!(
                        "{:.2} E s {:.2} lane {:?} v {:.2} | T s {:.2} v {:.2} a {:.2} | L s {:.2} | d {:.1} {:?} {:?}",
                        s.time,
                        s.ego.s,
                        s.ego.lane,
                        s.ego.v,
                        s.trailing.s,
                        s.trailing.v,
                        s.trailing.a,
                        s.lead.s,
                        s.distance_et,
                        s.safety,
                        s.decision
                    );
                }
                w.step_planner(EgoCommand::Jerk(0.0))?;
            }
            let m = w.metrics();
            let t = w.ground_truth();
            println!(
                "seed {seed} c {c}: hard {} coll {:?} ttm {:?} lc {:?} loss {:?} gave {:?} term {:?} steps {}",
                m.hard_brake,
                m.collision,
                m.time_to_merge,
                t.lane_change_time,
                t.speed_loss,
                t.gave_way,
                m.termination,
                m.planner_steps
            );
            Ok(())
        })??;
    }
    println!(
        "{:.1} ms per trial",
        t0.elapsed().as_secs_f64() * 1e3 / seeds as f64
    );
    Ok(())
}

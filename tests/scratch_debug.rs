use intent::core::Vec2;
use intent::sim::assisted::IntentAssistance;
use intent::sim::choice::{run_choice_trial, CandidateProgress, GoalChoice};
use intent::sim::scene::Scene;
use intent::sim::trial::{Assistance, TrialConfig};

struct Spy<'r, 'm> {
    inner: CandidateProgress<IntentAssistance<'r, 'm>>,
    k: usize,
}
impl Assistance for Spy<'_, '_> {
    fn reset(&mut self) {
        self.inner.reset()
    }
    fn task_progress(&mut self, g: usize) {
        self.inner.task_progress(g)
    }
    fn observe(&mut self, t: f64, p: Vec2, v: Vec2, r: Vec2) -> Option<usize> {
        let d = self.inner.observe(t, p, v, r);
        self.k += 1;
        if self.k % 10 == 0 {
            let w = self.inner.inner.goal_weights().unwrap();
            println!(
                "t {t:.2} p ({:.3},{:.3}) v ({:.3},{:.3}) w {:?} dec {:?}",
                p.x,
                p.y,
                v.x,
                v.y,
                w.iter()
                    .map(|x| (x * 100.0).round() / 100.0)
                    .collect::<Vec<_>>(),
                d
            );
        }
        d
    }
    fn force(&mut self, t: f64, p: Vec2, v: Vec2, l: usize, dt: f64) -> Vec2 {
        self.inner.force(t, p, v, l, dt)
    }
}

#[test]
#[ignore]
fn scratch() {
    let scene = Scene::from_json_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/scenes/three-goals.json"
    ))
    .unwrap();
    let model = intent::system::builtin::builtin_model().unwrap();
    let subject = intent::sim::operator::Subject::paper_subjects()[0].clone();
    let mut m = model.clone();
    m.goals.arbitration = intent::core::assist::GoalArbitration::MostProbable;
    let system = intent::sim::system::System::from_model(&m, Some(&scene)).unwrap();
    m.with_views(|views| {
        let mut spy = Spy {
            inner: CandidateProgress {
                inner: IntentAssistance::new(views, system, &scene).unwrap(),
                candidates: 3,
            },
            k: 0,
        };
        let choice = GoalChoice {
            goal: 2,
            first: None,
        };
        let r = run_choice_trial(
            &scene,
            &choice,
            &subject,
            &mut spy,
            &TrialConfig::default(),
            5,
        )
        .unwrap();
        println!("{:?}", r.metrics);
    })
    .unwrap();
}

#[test]
#[ignore]
fn scratch_times() {
    let scene = Scene::from_json_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/scenes/three-goals.json"
    ))
    .unwrap();
    for s in 0..4 {
        let subject = intent::sim::operator::Subject::paper_subjects()[s].clone();
        for seed in 0..12u64 {
            let choice = GoalChoice::draw(3, seed);
            let r = run_choice_trial(
                &scene,
                &choice,
                &subject,
                &mut intent::sim::trial::NoAssistance,
                &TrialConfig::default(),
                seed,
            )
            .unwrap();
            println!(
                "subj {s} seed {seed} {:?} time {:.2} completed {} entries {} pe {:.4}",
                choice,
                r.metrics.execution_time,
                r.metrics.completed,
                r.metrics.goal_entries,
                r.metrics.path_error
            );
        }
    }
}

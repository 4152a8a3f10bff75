//! Allocation-free checks of the hmm module: scoring (ring window and
//! slice), posteriors, Baum–Welch, Viterbi, the classifier and the
//! adaptation's expected counts and MAP estimate run with allocation
//! forbidden.

use super::count_allocations;
use intent::core::hmm::*;
use intent::core::rng::SplitMix64;

const N: usize = 5;
const MS: [usize; 2] = [32, 32];
const T: usize = 40;

struct Owned {
    start: Vec<f64>,
    trans: Vec<f64>,
    emis: Vec<f64>,
}

fn model(seed: u64, topology: Topology) -> Owned {
    let shape = Shape::new(N, &MS).unwrap();
    let mut m = Owned {
        start: vec![0.0; N],
        trans: vec![0.0; N * N],
        emis: vec![0.0; shape.emission_len()],
    };
    init_random(
        &shape,
        topology,
        seed,
        &mut m.start,
        &mut m.trans,
        &mut m.emis,
    )
    .unwrap();
    m
}

fn symbols(seed: u64, t: usize) -> Vec<u16> {
    let mut r = SplitMix64::new(seed);
    (0..t * 2).map(|_| r.next_below(32) as u16).collect()
}

#[test]
fn scoring_posteriors_and_viterbi_are_allocation_free() {
    let shape = Shape::new(N, &MS).unwrap();
    let m = model(1, Topology::default());
    let obs = symbols(2, T);
    let mut work = vec![0.0; viterbi_workspace_len(N) + posteriors_workspace_len(N, T)];
    let mut gamma = vec![0.0; T * N];
    let mut alpha = vec![0.0; T * N];
    let mut beta = vec![0.0; T * N];
    let mut scales = vec![0.0; T];
    let mut back = vec![0usize; viterbi_backpointers_len(N, T)];
    let mut path = vec![0usize; T];
    let mut ring_buf = vec![0u16; 10 * 2];
    let (sum, allocations) = count_allocations(|| {
        let view = HmmView::new(shape, &m.start, &m.trans, &m.emis).unwrap();
        let w = Window::new(&obs, 2).unwrap();
        let mut sum = log_likelihood(&view, &w, &mut work).unwrap();
        sum += log_likelihood_log_space(&view, &w, &mut work).unwrap();
        sum += posteriors(&view, &w, &mut work, &mut gamma).unwrap();
        sum += forward_scaled(&view, &w, &mut alpha, &mut scales).unwrap();
        backward_scaled(&view, &w, &scales, &mut beta, &mut work).unwrap();
        sum += viterbi(&view, &w, &mut work, &mut back, &mut path).unwrap();
        let mut ring = SymbolRing::new(&mut ring_buf, 2).unwrap();
        for tuple in obs.chunks(2) {
            ring.push(tuple).unwrap();
            sum += log_likelihood(&view, &ring.window(), &mut work).unwrap();
        }
        sum
    });
    assert!(sum.is_finite());
    assert_eq!(allocations, 0);
}

#[test]
fn adaptation_counts_and_map_estimate_are_allocation_free() {
    let shape = Shape::new(N, &MS).unwrap();
    let m = model(4, Topology::default());
    let obs = symbols(5, T);
    let mut work = vec![0.0; emission_counts_workspace_len(N, T)];
    let mut counts = vec![0.0; shape.emission_len()];
    let mut out = vec![0.0; shape.emission_len()];
    let (sum, allocations) = count_allocations(|| {
        let view = HmmView::new(shape, &m.start, &m.trans, &m.emis).unwrap();
        let mut sum = 0.0;
        for piece in obs.chunks(2 * 4) {
            let w = Window::new(piece, 2).unwrap();
            sum += accumulate_emission_counts(&view, &w, 0.5, &mut work, &mut counts).unwrap();
        }
        map_emissions(&view, &counts, 20.0, &mut out).unwrap();
        sum
    });
    assert!(sum.is_finite());
    assert_eq!(allocations, 0);
    assert!(out.iter().all(|&p| p > 0.0));
}

#[test]
fn baum_welch_is_allocation_free() {
    let shape = Shape::new(N, &MS).unwrap();
    let mut m = model(3, Topology::default());
    let lengths: Vec<usize> = (0..20).map(|k| 20 + k % 7).collect();
    let total: usize = lengths.iter().sum();
    let obs = symbols(4, total);
    let mut workspace = vec![0.0; baum_welch_workspace_len(&shape, 26)];
    let mut history = vec![0.0; 10];
    let settings = BaumWelchSettings {
        max_iterations: 10,
        fixed_start: Some(0),
        ..Default::default()
    };
    let (report, allocations) = count_allocations(|| {
        let data = Sequences::new(&obs, &lengths, 2).unwrap();
        let mut model = HmmMut::new(shape, &mut m.start, &mut m.trans, &mut m.emis).unwrap();
        baum_welch(&mut model, &data, &settings, &mut workspace, &mut history).unwrap()
    });
    assert!(report.iterations >= 2 && report.log_likelihood.is_finite());
    assert_eq!(allocations, 0);
}

#[test]
fn classifier_is_allocation_free() {
    let shape = Shape::new(N, &MS).unwrap();
    let owned: Vec<Owned> = (0..4).map(|c| model(10 + c, Topology::default())).collect();
    let views: Vec<HmmView<'_>> = owned
        .iter()
        .map(|m| HmmView::new(shape, &m.start, &m.trans, &m.emis).unwrap())
        .collect();
    let mut log_priors = [0.0; 4];
    uniform_log_priors(&mut log_priors);
    let obs = symbols(5, T);
    let mut work = vec![0.0; 2 * N];
    let (mut ll, mut post) = ([0.0; 4], [0.0; 4]);
    let mut confusion = [0u64; 16];
    let mut packed = vec![0.0; Classifier::packed_len(&views)];
    let (decided, allocations) = count_allocations(|| {
        let classifier = Classifier::new_packed(&views, &log_priors, &mut packed).unwrap();
        let w = Window::new(&obs, 2).unwrap();
        let decided = classifier
            .classify(&w, &mut work, &mut ll, &mut post)
            .unwrap();
        confusion_matrix(&[0, 1, 2], &[0, 1, 1], 4, &mut confusion).unwrap();
        decided
    });
    assert!(decided.is_some());
    assert!((post.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    assert_eq!(allocations, 0);
}

//! LBG training and nearest-codeword encoding allocate nothing: every
//! buffer is the caller's.

use super::count_allocations;
use intent::core::vq::{
    lbg, required_history_len, Codebook, LbgParams, LbgStep, LbgWorkspace, PreparedCodebook,
};

#[test]
fn training_and_encoding_are_allocation_free() {
    let dim = 9;
    let n = 600;
    // A deterministic spread of vectors, made before the counted scope.
    let vectors: Vec<f32> = (0..n * dim)
        .map(|i| ((i * 7919) % 1000) as f32 / 1000.0)
        .collect();
    let params = LbgParams {
        size: 12,
        ..LbgParams::default()
    };
    let len = LbgWorkspace::required_len(n, dim, params.size);
    let mut f64s = vec![0.0f64; len.f64s];
    let mut f32s = vec![0.0f32; len.f32s];
    let mut u16s = vec![0u16; len.u16s];
    let mut history = vec![LbgStep::default(); required_history_len(&params)];
    let mut codebook = vec![0.0f32; params.size * dim];
    let mut symbols = vec![0u16; n];
    let mut fast_symbols = vec![0u16; n];
    let mut prepared = vec![0.0f32; PreparedCodebook::required_len(params.size, dim)];

    let (result, allocations) = count_allocations(|| {
        let workspace = LbgWorkspace {
            f64s: &mut f64s,
            f32s: &mut f32s,
            u16s: &mut u16s,
        };
        let report = lbg::train(
            &vectors,
            dim,
            &params,
            &mut codebook,
            workspace,
            &mut history,
        )?;
        let cb = Codebook::new(&codebook, dim)?;
        cb.encode(&vectors, &mut symbols)?;
        let one = cb.nearest(&vectors[..dim])?;
        let d = cb.distortion(&vectors)?;
        let fast = PreparedCodebook::prepare(&cb, &mut prepared)?;
        fast.encode(&vectors, &mut fast_symbols)?;
        fast.nearest(&vectors[..dim])?;
        fast.distortion(&vectors)?;
        Ok::<_, intent::core::Error>((report, one, d))
    });
    let (report, one, d) = result.unwrap();
    assert_eq!(allocations, 0);
    assert!(report.iterations > 0);
    assert_eq!(usize::from(symbols[0]), one.index);
    assert_eq!(d, report.distortion);
    assert_eq!(fast_symbols, symbols);
}

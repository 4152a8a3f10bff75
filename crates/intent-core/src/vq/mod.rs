//! Vector quantisation: LBG codebooks and nearest-codeword encoding.

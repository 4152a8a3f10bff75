//! MCAP reading and replay input of arbitrary bytes.
//!
//! The bytes are written to a file on tmpfs (`/dev/shm`, else the temp dir)
//! and go through every reader the CLI uses: the linear read
//! (`read_log`), the summary (`read_summary`), the replay stream
//! (`read_stream`), the trial-log reader (`own::read_trial_log`) and the
//! annotated copy (`AnnotatedWriter`). Properties: no panic, no abort; the
//! report's counts agree with what the visitor saw; the annotated copy of
//! whatever was read is itself an intact MCAP file with the same messages.
#![no_main]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use intent::log::{self, own, LogError, LogVisitor, MessageRef, StreamOptions};
use libfuzzer_sys::fuzz_target;

fn dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = Path::new("/dev/shm");
        let base = if base.is_dir() {
            base.to_path_buf()
        } else {
            std::env::temp_dir()
        };
        let d = base.join(format!("intent-fuzz-mcap-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("fuzz scratch folder");
        d
    })
}

#[derive(Default)]
struct Seen {
    messages: u64,
    per_channel: std::collections::BTreeMap<u16, u64>,
}

impl LogVisitor for Seen {
    fn message(&mut self, m: MessageRef<'_>) -> Result<(), LogError> {
        assert_eq!(m.header.channel_id, m.channel.id);
        self.messages += 1;
        *self.per_channel.entry(m.channel.id).or_insert(0) += 1;
        Ok(())
    }
}

fuzz_target!(|data: &[u8]| {
    let input = dir().join("in.mcap");
    std::fs::write(&input, data).expect("write fuzz input");

    let mut seen = Seen::default();
    match log::read_log(&input, &mut seen) {
        Err(LogError::NotMcap { .. }) => {
            assert!(data.len() < 8 || &data[..8] != b"\x89MCAP0\r\n");
            return;
        }
        Err(e) => panic!("unexpected read error on a file that exists: {e}"),
        Ok(report) => {
            assert_eq!(report.messages, seen.messages);
            for (id, c) in &report.channels {
                assert_eq!(c.messages, seen.per_channel.get(id).copied().unwrap_or(0));
            }
            assert_eq!(report.file_len, data.len() as u64);
            for f in &report.faults {
                let _ = f.to_string();
                assert!(f.messages_before <= report.messages);
            }
        }
    }
    let _ = log::read_summary(&input);
    if let Ok(stream) = log::read_stream(&input, &StreamOptions::default()) {
        assert!(stream.messages_used <= stream.report.messages);
        for s in &stream.segments {
            assert!(!s.is_empty());
            if let Some(p) = &s.position {
                assert_eq!(p.len(), s.len());
            }
            if let Some(l) = &s.labels {
                assert_eq!(l.len(), s.len());
            }
        }
    }
    let _ = own::read_trial_log(&input);

    // The annotated copy (`replay --out`): whatever was read is written out
    // as an intact file holding exactly those messages.
    let output = dir().join("out.mcap");
    let copied = log::AnnotatedWriter::create(&input, &output)
        .and_then(|w| w.commit())
        .expect("copying a readable file to tmpfs succeeds");
    let mut again = Seen::default();
    let back = log::read_log(&output, &mut again).expect("the copy is an MCAP file");
    assert!(
        back.faults.is_empty(),
        "the copy is damaged: {:?}",
        back.faults
    );
    assert_eq!(back.messages, copied.messages);
    let _ = std::fs::remove_file(&output);
});

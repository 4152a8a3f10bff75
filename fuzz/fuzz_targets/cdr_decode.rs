//! CDR decoding of arbitrary payloads: the three ROS 2 geometry decoders
//! never panic, agree with `endian()` on which headers they accept, and
//! return a `frame_id` that lies inside the payload.
#![no_main]

use intent::log::cdr;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let endian = cdr::endian(data);
    let pose = cdr::decode_pose_stamped(data);
    let twist = cdr::decode_twist_stamped(data);
    let vector = cdr::decode_vector3_stamped(data);
    let frames = [
        pose.as_ref().ok().map(|m| m.header.frame_id),
        twist.as_ref().ok().map(|m| m.header.frame_id),
        vector.as_ref().ok().map(|m| m.header.frame_id),
    ];
    for frame in frames.into_iter().flatten() {
        assert!(
            endian.is_ok(),
            "decoded a payload whose header endian() rejects"
        );
        // The borrowed string is a slice of the payload.
        let start = frame.as_ptr() as usize;
        let base = data.as_ptr() as usize;
        assert!(start >= base && start + frame.len() <= base + data.len());
    }
    // A PoseStamped body is a Vector3Stamped body followed by more fields:
    // whatever decodes as a pose also decodes as a vector with the same header.
    if let (Ok(p), Ok(v)) = (&pose, &vector) {
        assert_eq!(p.header, v.header);
        assert_eq!(p.position.map(f64::to_bits), v.vector.map(f64::to_bits));
    }
    // Field sizes: pose (header + 7 f64) ⊇ twist (header + 6 f64) ⊇ vector
    // (header + 3 f64), all 8-aligned after the header.
    if pose.is_ok() {
        assert!(twist.is_ok(), "a pose payload must hold a twist payload");
    }
    if let Ok(t) = &twist {
        let v = vector
            .as_ref()
            .expect("a twist payload must hold a vector payload");
        assert_eq!(t.header, v.header);
        assert_eq!(t.linear.map(f64::to_bits), v.vector.map(f64::to_bits));
    }
    if let Ok(m) = &pose {
        let _ = m.header.stamp_ns();
    }
});

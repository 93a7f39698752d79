//! Bit fingerprints of the blobs of every peer image (ignored: a check that a speed change
//! alters no output bit). Prints one hash per setting, over `default()` and `planetary()`,
//! each with `parallel` on and off; `SAL_FP_WANT="h1 h2"` makes it assert them.
//!
//! `RAYON_NUM_THREADS=1|2 cargo test -p pmslam-features --release --test saliency_fingerprint
//! -- --ignored --nocapture`
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "a developer check, not library code")]

mod saliency_common;

use pmslam_features::saliency::{Blob, Saliency, SaliencyParams};

/// FNV-1a over 64-bit words.
fn mix(h: &mut u64, v: u64) {
    for b in v.to_le_bytes() {
        *h ^= u64::from(b);
        *h = h.wrapping_mul(0x100_0000_01b3);
    }
}

fn hash_blobs(h: &mut u64, blobs: &[Blob]) {
    mix(h, blobs.len() as u64);
    for b in blobs {
        for v in b.centroid.iter().chain(&b.ground_contact).chain(&b.bbox) {
            mix(h, v.to_bits());
        }
        mix(h, b.area_px.to_bits());
        mix(h, b.mean_saliency.to_bits());
        for v in b.descriptor.to_array() {
            mix(h, v.to_bits());
        }
    }
}

#[test]
#[ignore = "a developer check: reads the peers' images"]
fn blob_fingerprints() {
    let dir = saliency_common::images_dir();
    let Ok(rd) = std::fs::read_dir(&dir) else { return };
    let mut files: Vec<_> = rd.map(|e| e.unwrap().path()).collect();
    files.retain(|p| p.extension().is_some_and(|e| e == "png"));
    files.sort();
    let mut got = Vec::new();
    for (name, base) in
        [("default", SaliencyParams::default()), ("planetary", SaliencyParams::planetary())]
    {
        let mut per_par = Vec::new();
        for parallel in [false, true] {
            let mut sal = Saliency::new(SaliencyParams { parallel, ..base.clone() }).unwrap();
            let mut h = 0xcbf2_9ce4_8422_2325u64;
            let mut n = 0;
            for path in &files {
                let img = pmslam_features::gray::load_gray(path).unwrap();
                let blobs = sal.detect(&img);
                n += blobs.len();
                hash_blobs(&mut h, &blobs);
            }
            eprintln!(
                "{name} parallel={parallel}: {} images, {n} blobs, hash {h:016x}",
                files.len()
            );
            per_par.push(h);
        }
        assert_eq!(per_par[0], per_par[1], "{name}: parallel and sequential differ");
        got.push(format!("{:016x}", per_par[0]));
    }
    eprintln!("fingerprints: {}", got.join(" "));
    if let Ok(want) = std::env::var("SAL_FP_WANT") {
        let want: Vec<&str> = want.split_whitespace().collect();
        assert_eq!(got, want, "blob fingerprints changed");
    }
}

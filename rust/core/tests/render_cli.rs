//! The CLI's picture commands: `preview` (a contact sheet PNG) and `bench-render` (timings).

mod common;

use common::{cli, mesh};
use std::process::Command;

#[test]
fn preview_writes_a_sheet_of_meshes_by_azimuths() {
    let dir = std::env::temp_dir().join(format!("metahandles-render-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("sheet.png");
    let (a, b) = (mesh("clean/spot.obj"), mesh("clean/decimated-knight.off"));
    let r = cli(&[
        "preview".as_ref(),
        a.as_os_str(),
        b.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--azimuths".as_ref(),
        "0,90,180".as_ref(),
        "--size".as_ref(),
        "64".as_ref(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&out).unwrap()));
    let info = decoder.read_info().unwrap().info().clone();
    // three 64-pixel columns and two rows, with labels, gaps and margins
    assert!(info.width > 3 * 64 + 2 * 6 + 20 && info.width < 3 * 64 + 400, "width {}", info.width);
    assert!(info.height > 2 * 64 + 6 + 20 && info.height < 2 * 64 + 80, "height {}", info.height);
    // a file that is not a mesh: a clear message, no PNG
    let bad = dir.join("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nf 1 2 3\n").unwrap();
    let out2 = dir.join("none.png");
    let r = cli(&["preview".as_ref(), bad.as_os_str(), "-o".as_ref(), out2.as_os_str()]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("bad.obj"), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(!out2.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn preview_refuses_angles_that_are_not_finite() {
    let dir = std::env::temp_dir().join(format!("metahandles-render-cli-angles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("sheet.png");
    let spot = mesh("clean/spot.obj");
    // They drew blank tiles and exited 0.
    for (option, value) in [("--elevation", "nan"), ("--azimuths", "0,inf"), ("--azimuths", "nan,90")] {
        let r = cli(&[
            "preview".as_ref(),
            spot.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            option.as_ref(),
            value.as_ref(),
        ]);
        let text = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{option} {value}: {text}");
        assert!(text.contains(&format!("for '{option}")) && text.contains("not a finite number of degrees"), "{text}");
        assert!(!out.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// bench-render's row for the knight split once (2 timed views), at `threads` rayon threads
/// when given.
fn knight_bench_row(threads: Option<&str>) -> String {
    let m = mesh("clean/decimated-knight.off");
    let mut command = Command::new(env!("CARGO_BIN_EXE_metahandles"));
    command.args([
        "bench-render".as_ref(),
        m.as_os_str(),
        "--runs".as_ref(),
        "2".as_ref(),
        "--subdivide".as_ref(),
        "1".as_ref(),
    ]);
    if let Some(t) = threads {
        command.env("RAYON_NUM_THREADS", t);
    }
    let r = command.output().unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let text = String::from_utf8_lossy(&r.stdout);
    text.lines().find(|l| l.starts_with("decimated-knight.off")).expect("a row for the mesh").to_string()
}

#[test]
fn bench_render_reports_each_mesh() {
    let row = knight_bench_row(None);
    let cols: Vec<&str> = row.split_whitespace().collect();
    // 1000 faces split once: 4000 faces; both timings are numbers, then the output's digest
    assert!(cols.contains(&"4000"), "{row}");
    let n = cols.len();
    assert!(cols[n - 3..n - 1].iter().all(|c| c.parse::<f64>().is_ok()), "{row}");
    let digest = cols[n - 1];
    assert!(digest.len() == 16 && u64::from_str_radix(digest, 16).is_ok(), "{row}");
    // the same views render the same bits in another process and with another thread count
    let row_again = knight_bench_row(Some("1"));
    assert_eq!(row_again.split_whitespace().last(), Some(digest), "{row} vs {row_again}");
}

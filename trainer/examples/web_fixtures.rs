//! Writes the meshes the browser test uploads (`web/run-tests.sh` runs this, then the native
//! `lbssd spectrum`, `encode` and `match` on the same files):
//!
//! ```text
//! cargo run -p lbssd-trainer --example web_fixtures -- OUT_DIR
//! ```
//!
//! - `worm_a.obj`, `worm_b.ply`: poses 20 and 21 of the demo's worm family with seed 77 (1,682
//!   vertices each, same vertex ids; not among the demo's training or test poses), in two
//!   formats so that both parsers run in the browser.
//! - `broken.off`: an OFF file whose face names vertex 7 of a 4-vertex mesh (line 8).
//! - `worm_flip.obj`: `worm_a.obj` with face 100 turned over (its last two corners swapped), so
//!   that its faces are not consistently oriented: `lbssd correspond` refuses it with the
//!   orientation cue, and so must the page.
//!
//! With `--bench` it writes the eigensolver benchmark's meshes instead (`web/bench-eigen.mjs`):
//! `worm5k.off` (4,898 vertices) and `worm12k.off` (12,542 vertices), finer worms of the same
//! family (pose 3, seed 5).

use lbssd_trainer::geometry::mesh::{write_ply_to, Mesh};
use lbssd_trainer::geometry::shapes::worm::{worm, WormParams};
use std::io::Write;
use std::path::PathBuf;

fn write_obj(path: &std::path::Path, mesh: &Mesh) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "# worm pose, lbssd web_fixtures")?;
    for v in &mesh.vertices {
        writeln!(w, "v {} {} {}", v[0], v[1], v[2])?;
    }
    for f in &mesh.faces {
        writeln!(w, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1)?;
    }
    w.flush()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<_> = std::env::args_os().skip(1).collect();
    let bench = args.first().is_some_and(|a| a == "--bench");
    if bench {
        args.remove(0);
    }
    let dir: PathBuf = args
        .first()
        .ok_or("usage: web_fixtures [--bench] OUT_DIR")?
        .into();
    std::fs::create_dir_all(&dir)?;
    if bench {
        for (name, rings, around, cap_rings) in
            [("worm5k.off", 120, 36, 8), ("worm12k.off", 185, 60, 12)]
        {
            let p = WormParams {
                rings,
                around,
                cap_rings,
                ..WormParams::default()
            };
            let mesh = worm(&p, 3, 5);
            let mut w = std::io::BufWriter::new(std::fs::File::create(dir.join(name))?);
            lbssd_trainer::geometry::mesh::write_off_to(&mut w, &mesh)?;
            w.flush()?;
            println!("{name}: {} vertices", mesh.vertices.len());
        }
        return Ok(());
    }
    let p = WormParams::default();
    let a = worm(&p, 20, 77);
    write_obj(&dir.join("worm_a.obj"), &a)?;
    let mut flipped = a.clone();
    flipped.faces[100].swap(1, 2);
    write_obj(&dir.join("worm_flip.obj"), &flipped)?;
    let mut ply = std::io::BufWriter::new(std::fs::File::create(dir.join("worm_b.ply"))?);
    write_ply_to(&mut ply, &worm(&p, 21, 77), None)?;
    ply.flush()?;
    std::fs::write(
        dir.join("broken.off"),
        "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 7\n",
    )?;
    println!(
        "wrote worm_a.obj, worm_b.ply, broken.off, worm_flip.obj to {}",
        dir.display()
    );
    Ok(())
}

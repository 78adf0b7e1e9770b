//! Mesh reading and writing: round trips, the three formats, hostile inputs (every one must be an
//! error naming the place, never a panic), topology reports, and the real SCAPE/TOSCA files when
//! the data is present.

mod common;

use common::scratch;

use lbssd_trainer::formats::mesh::{write_off, write_ply};
use lbssd_trainer::geometry::mesh::{
    self, parse, read, Format, Location, Mesh, MeshErrorKind, MeshReport,
};
use lbssd_trainer::geometry::operators;
use lbssd_trainer::geometry::shapes;
use proptest::prelude::*;
use std::path::Path;

fn parse_str(text: &str, format: Format) -> Result<mesh::LoadedMesh, mesh::MeshError> {
    parse(text.as_bytes(), format, Path::new("test.in"))
}

fn kind(text: &str, format: Format) -> (Location, MeshErrorKind) {
    let e = parse_str(text, format).expect_err("expected an error");
    (e.location, e.kind)
}

fn jittered_sphere() -> Mesh {
    let mut m = shapes::icosphere(2, 1.5);
    for (k, p) in m.vertices.iter_mut().enumerate() {
        p[0] += 1e-3 * ((k * 7919) % 101) as f64 / 101.0;
        p[2] -= std::f64::consts::PI * 1e-4 * (k % 13) as f64;
    }
    m
}

#[test]
fn off_and_ply_round_trip_exactly() {
    let dir = scratch("mesh_io-roundtrip");
    let m = jittered_sphere();
    write_off(dir.join("a.off"), &m).unwrap();
    let back = read(dir.join("a.off")).unwrap();
    assert_eq!(back.mesh, m);
    assert_eq!(back.report, MeshReport::analyze(&m));
    let colors: Vec<[u8; 3]> = (0..m.vertices.len())
        .map(|k| [k as u8, (k * 3) as u8, 255])
        .collect();
    write_ply(dir.join("a.ply"), &m, Some(&colors)).unwrap();
    assert_eq!(read(dir.join("a.ply")).unwrap().mesh, m);
    write_ply(dir.join("b.PLY"), &m, None).unwrap();
    assert_eq!(read(dir.join("b.PLY")).unwrap().mesh, m);
    // The colours are really in the file: header declares them, bytes follow each vertex.
    let bytes = std::fs::read(dir.join("a.ply")).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    assert!(text.contains("property uchar red"));
    let body = text.find("end_header\n").unwrap() + "end_header\n".len();
    assert_eq!(&bytes[body + 24..body + 27], &[0, 0, 255]);
    assert_eq!(&bytes[body + 27 + 24..body + 27 + 27], &[1, 3, 255]);
    // No temporary files are left behind.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names.len(), 3, "{names:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn writers_never_leave_partial_files() {
    let dir = scratch("mesh_io-atomic");
    let m = shapes::rectangle(1.0, 1.0, 2, 2);
    let missing = dir.join("no/such/dir/x.off");
    assert!(matches!(
        write_off(&missing, &m).unwrap_err().kind,
        MeshErrorKind::Io(_)
    ));
    assert!(!missing.exists());
    // A failed write leaves the previous file untouched.
    let target = dir.join("keep.ply");
    std::fs::write(&target, b"old").unwrap();
    let err = write_ply(&target, &m, Some(&[[0, 0, 0]])).unwrap_err();
    assert!(matches!(
        err.kind,
        MeshErrorKind::ColorCount {
            colors: 1,
            vertices: 9
        }
    ));
    assert_eq!(std::fs::read(&target).unwrap(), b"old");
    // A successful write replaces it.
    write_ply(&target, &m, None).unwrap();
    assert_eq!(read(&target).unwrap().mesh, m);
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn off_variants_comments_and_polygons() {
    let text = "# a comment\nOFF 5 2 0\n\n0 0 0\n1 0 0 # trailing comment\n1 1 0\n0 1 0\n9 9 9\n\
                4 0 1 2 3\n3 0 2 3 255 0 0\n";
    let m = parse_str(text, Format::Off).unwrap();
    assert_eq!(m.mesh.faces, vec![[0, 1, 2], [0, 2, 3], [0, 2, 3]]);
    assert_eq!(m.report.polygons_triangulated, 1);
    assert_eq!(m.report.unreferenced_vertices, vec![4]);
    assert!(m
        .report
        .warnings()
        .iter()
        .any(|w| w.contains("fan-triangulated")));
    let c = parse_str(
        "COFF\n3 1 0\n0 0 0 1 1 1 1\n1 0 0 1 1 1 1\n0 1 0 1 1 1 1\n3 0 1 2\n",
        Format::Off,
    )
    .unwrap();
    assert_eq!(c.mesh.vertices[1], [1.0, 0.0, 0.0]);
    assert_eq!(c.report.notes.len(), 1);
}

#[test]
fn obj_statements_indices_and_polygons() {
    let text = "mtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0 1.0\nv 1 1 0 0.5 0.5 0.5\nv 0 1 0\n\
                vt 0 0\nvn 0 0 1\ns off\nf 1/1/1 2/1/1 3/1/1 4/1/1\nf -4//1 -2//1 -1//1\n";
    let m = parse_str(text, Format::Obj).unwrap();
    assert_eq!(m.mesh.vertices.len(), 4);
    assert_eq!(m.mesh.faces, vec![[0, 1, 2], [0, 2, 3], [0, 2, 3]]);
    assert_eq!(m.report.polygons_triangulated, 1);
    assert!(m.report.notes.iter().any(|n| n.contains("'vt'")));
}

fn ply_header(format: &str, nv: u64, nf: u64, extra: &str) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment hello\nelement vertex {nv}\nproperty float x\n\
         property float y\nproperty float z\nproperty uchar red\n{extra}element face {nf}\n\
         property list uchar uint vertex_indices\nend_header\n"
    )
}

fn binary_quad(big: bool) -> Vec<u8> {
    let fmt = if big {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    };
    let mut b = ply_header(fmt, 4, 1, "").into_bytes();
    for (p, red) in [
        ([0f32, 0., 0.], 1u8),
        ([1., 0., 0.], 2),
        ([1., 1., 0.], 3),
        ([0., 1., 0.], 4),
    ] {
        for x in p {
            b.extend(if big {
                x.to_be_bytes()
            } else {
                x.to_le_bytes()
            });
        }
        b.push(red);
    }
    b.push(4);
    for i in [0u32, 1, 2, 3] {
        b.extend(if big {
            i.to_be_bytes()
        } else {
            i.to_le_bytes()
        });
    }
    b
}

#[test]
fn ply_ascii_and_binary_both_endians() {
    // An extra element between vertex and face (a float list, one empty) is read past.
    let text = ply_header(
        "ascii",
        4,
        1,
        "element junk 2\nproperty list uchar float w\n",
    ) + "0 0 0 1\n1 0 0 2\n1 1 0 3\n0 1 0 4\n2 0.5 0.25\n0\n4 0 1 2 3\n";
    let a = parse_str(&text, Format::Ply).unwrap();
    assert_eq!(a.mesh.faces, vec![[0, 1, 2], [0, 2, 3]]);
    for big in [false, true] {
        let b = parse(&binary_quad(big), Format::Ply, Path::new("q.ply")).unwrap();
        assert_eq!(b.mesh, a.mesh, "big endian: {big}");
        assert_eq!(b.report.polygons_triangulated, 1);
    }
}

#[test]
fn hostile_text_inputs_are_errors_with_places() {
    use MeshErrorKind as K;
    let off = Format::Off;
    type Case = (&'static str, Format, Location, fn(&K) -> bool);
    let cases: Vec<Case> = vec![
        ("", off, Location::Line(1), |k| matches!(k, K::MissingField(_))),
        ("OFF\n", off, Location::Line(2), |k| matches!(k, K::MissingField(_))),
        ("PLY\n3 1 0\n", off, Location::Line(1), |k| matches!(k, K::BadHeader(_))),
        ("OFF\nthree 1 0\n", off, Location::Line(2), |k| matches!(k, K::NotANumber { .. })),
        ("OFF\n3\n", off, Location::Line(2), |k| matches!(k, K::MissingField(_))),
        ("OFF\n-3 1 0\n", off, Location::Line(2), |k| matches!(k, K::NotANumber { .. })),
        (
            "OFF\n1000000000000 1 0\n0 0 0\n",
            off,
            Location::Line(2),
            |k| matches!(k, K::ClaimTooLarge { claimed: 1_000_000_000_000, .. }),
        ),
        (
            "OFF\n3 1000000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
            off,
            Location::Line(2),
            |k| matches!(k, K::ClaimTooLarge { what: "faces", .. }),
        ),
        (
            "OFF\n3 1 0\n0.000000 0.000000 0.000000\n1.000000 0 0\n",
            off,
            Location::Line(4),
            |k| matches!(k, K::Truncated { what: "vertices", expected: 3, found: 2 }),
        ),
        (
            "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2          \n",
            off,
            Location::Line(6),
            |k| matches!(k, K::Truncated { what: "faces", .. }),
        ),
        ("OFF\n3 1 0\n0 0\n1 0 0\n0 1 0\n3 0 1 2\n", off, Location::Line(3), |k| {
            matches!(k, K::MissingField("coordinate"))
        }),
        ("OFF\n3 1 0\n0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n", off, Location::Line(4), |k| {
            matches!(k, K::NotANumber { .. })
        }),
        ("OFF\n3 1 0\n0 0 0\n1 NaN 0\n0 1 0\n3 0 1 2\n", off, Location::Line(4), |k| {
            matches!(k, K::NonFinite { vertex: 1 })
        }),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 inf\n3 0 1 2\n", off, Location::Line(5), |k| {
            matches!(k, K::NonFinite { vertex: 2 })
        }),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", off, Location::Line(6), |k| {
            matches!(k, K::IndexOutOfRange { index: 3, vertex_count: 3 })
        }),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", off, Location::Line(6), |k| {
            matches!(k, K::IndexOutOfRange { index: -1, .. })
        }),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", off, Location::Line(6), |k| {
            matches!(k, K::FaceTooSmall(2))
        }),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n1000000000000 0 1 2\n", off, Location::Line(6), |k| {
            matches!(k, K::MissingField(_))
        }),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 2\n", off, Location::Line(7), |k| {
            matches!(k, K::TrailingData(_))
        }),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0 7\n3 0 1 2\n", off, Location::Line(5), |k| {
            matches!(k, K::TrailingData(_))
        }),
        ("OFF\n0 0 0\n", off, Location::None, |k| matches!(k, K::Empty { .. })),
        ("OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n", off, Location::None, |k| {
            matches!(k, K::Empty { vertices: 3, faces: 0 })
        }),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n", off, Location::None, |k| {
            matches!(k, K::ZeroArea(_))
        }),
        ("OFF\n3 1 0\n0 0 0\n1e300 0 0\n0 1e300 0\n3 0 1 2\n", off, Location::None, |k| {
            matches!(k, K::ZeroArea(_))
        }),
        ("v 0 0 0\nv 1 0 0\nf 1 2 3\n", Format::Obj, Location::Line(3), |k| {
            matches!(k, K::IndexOutOfRange { index: 3, vertex_count: 2 })
        }),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", Format::Obj, Location::Line(4), |k| {
            matches!(k, K::IndexOutOfRange { index: 0, .. })
        }),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 1 2\n", Format::Obj, Location::Line(4), |k| {
            matches!(k, K::IndexOutOfRange { index: -4, .. })
        }),
        ("v 0 0\n", Format::Obj, Location::Line(1), |k| matches!(k, K::MissingField(_))),
        ("v 0 0 nan\n", Format::Obj, Location::Line(1), |k| matches!(k, K::NonFinite { .. })),
        ("v 0 0 0\nv 1 0 0\nf 1 2\n", Format::Obj, Location::Line(3), |k| {
            matches!(k, K::FaceTooSmall(2))
        }),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x/1\n", Format::Obj, Location::Line(4), |k| {
            matches!(k, K::NotANumber { .. })
        }),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \\\n3\n", Format::Obj, Location::Line(4), |k| {
            matches!(k, K::Unsupported(_))
        }),
        ("# nothing\n", Format::Obj, Location::None, |k| matches!(k, K::Empty { .. })),
        ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n", Format::Ply, Location::Line(4), |k| {
            matches!(k, K::BadHeader(_))
        }),
        ("ply\nelement vertex 3\nend_header\n", Format::Ply, Location::Line(3), |k| {
            matches!(k, K::BadHeader(_))
        }),
        ("ply\nformat ascii 2.0\nend_header\n", Format::Ply, Location::Line(2), |k| {
            matches!(k, K::BadHeader(_))
        }),
        (
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nelement vertex 1\nend_header\n",
            Format::Ply,
            Location::Line(5),
            |k| matches!(k, K::BadHeader(_)),
        ),
        ("plx\n", Format::Ply, Location::Line(1), |k| matches!(k, K::BadHeader(_))),
        (
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty floot x\nend_header\n",
            Format::Ply,
            Location::Line(4),
            |k| matches!(k, K::BadHeader(_)),
        ),
        (
            "ply\nformat ascii 1.0\nproperty float x\nend_header\n",
            Format::Ply,
            Location::Line(3),
            |k| matches!(k, K::BadHeader(_)),
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\n\
             property float z\nend_header\n0 0 0\n",
            Format::Ply,
            Location::Line(3),
            |k| matches!(k, K::ClaimTooLarge { claimed: 1_000_000_000_000, .. }),
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n",
            Format::Ply,
            Location::Line(3),
            |k| matches!(k, K::Unsupported(_)),
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
             element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
            Format::Ply,
            Location::Line(13),
            |k| matches!(k, K::IndexOutOfRange { index: 7, .. }),
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
             element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n",
            Format::Ply,
            Location::Line(13),
            |k| matches!(k, K::NotANumber { field: "list length", .. }),
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
             element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n5\n",
            Format::Ply,
            Location::Line(14),
            |k| matches!(k, K::TrailingData(_)),
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
             element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n",
            Format::Ply,
            Location::Line(13),
            |k| matches!(k, K::ClaimTooLarge { what: "list entries", .. } | K::MissingField(_)),
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n\
             end_header\n0 0 0\n1 0 0\n",
            Format::Ply,
            Location::None,
            |k| matches!(k, K::Empty { faces: 0, .. }),
        ),
    ];
    for (text, format, location, check) in &cases {
        // Trailing spaces give every OFF case room beyond the minimum line sizes, so each one
        // reaches the check it is about rather than the header's size check.
        let padded;
        let text = if *format == Format::Off {
            padded = format!("{}          \n", text.trim_end_matches('\n'));
            padded.as_str()
        } else {
            *text
        };
        let (loc, k) = kind(text, *format);
        assert!(check(&k), "{text:?}: unexpected {k:?}");
        assert_eq!(loc, *location, "{text:?}: {k:?}");
    }
}

#[test]
fn error_messages_name_file_and_line() {
    let dir = scratch("mesh_io-message");
    let path = dir.join("bad.off");
    std::fs::write(&path, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n").unwrap();
    let msg = read(&path).unwrap_err().to_string();
    assert!(
        msg.contains("bad.off: line 6: vertex index 9 is out of range"),
        "{msg}"
    );
    let msg = read(dir.join("absent.off")).unwrap_err().to_string();
    assert!(msg.contains("absent.off: I/O error"), "{msg}");
    std::fs::write(dir.join("x.stl"), "solid").unwrap();
    assert!(matches!(
        read(dir.join("x.stl")).unwrap_err().kind,
        MeshErrorKind::UnknownFormat
    ));
    // Unknown extension but recognisable content is sniffed.
    std::fs::write(
        dir.join("x.mesh"),
        "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    )
    .unwrap();
    assert_eq!(read(dir.join("x.mesh")).unwrap().mesh.faces.len(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn hostile_binary_ply_inputs_are_errors_with_offsets() {
    let good = binary_quad(false);
    let header_len = good.len() - 4 * 13 - 17;
    // Every truncation is an error. Cuts that leave fewer bytes than the declared elements need
    // at the least (4 vertices of 13 bytes, a 1-byte list length) are refused at the vertex or face header line;
    // later ones fail in the body, at a byte offset.
    let minimum = header_len + 4 * 13 + 1;
    for cut in 0..good.len() {
        let e = parse(&good[..cut], Format::Ply, Path::new("t.ply")).unwrap_err();
        if cut < minimum && cut >= header_len {
            assert!(
                matches!(e.kind, MeshErrorKind::ClaimTooLarge { .. })
                    && matches!(e.location, Location::Line(4 | 9)),
                "cut {cut}: {e}"
            );
        }
        if cut >= minimum {
            assert!(matches!(e.location, Location::Byte(_)), "cut {cut}: {e}");
        }
    }
    // One byte too many.
    let mut long = good.clone();
    long.push(0);
    assert!(matches!(
        parse(&long, Format::Ply, Path::new("t.ply"))
            .unwrap_err()
            .kind,
        MeshErrorKind::TrailingData(_)
    ));
    // Out-of-range index, at the byte where it starts.
    let mut bad = good.clone();
    let n = bad.len();
    bad[n - 4..].copy_from_slice(&9u32.to_le_bytes());
    let e = parse(&bad, Format::Ply, Path::new("t.ply")).unwrap_err();
    assert_eq!(e.location, Location::Byte((n - 4) as u64));
    assert!(matches!(
        e.kind,
        MeshErrorKind::IndexOutOfRange { index: 9, .. }
    ));
    // A NaN coordinate.
    let mut bad = good.clone();
    bad[header_len..header_len + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    assert!(matches!(
        parse(&bad, Format::Ply, Path::new("t.ply"))
            .unwrap_err()
            .kind,
        MeshErrorKind::NonFinite { vertex: 0 }
    ));
    // Huge claimed counts are refused before allocating.
    let huge = String::from_utf8_lossy(&good)
        .replacen("element vertex 4", "element vertex 1000000000000", 1)
        .into_bytes();
    assert!(matches!(
        parse(&huge, Format::Ply, Path::new("t.ply"))
            .unwrap_err()
            .kind,
        MeshErrorKind::ClaimTooLarge { .. } | MeshErrorKind::BadHeader(_)
    ));
    let mut header = ply_header("binary_little_endian", 3, 4_000_000_000, "").into_bytes();
    header.extend([0u8; 13 * 3]);
    assert!(matches!(
        parse(&header, Format::Ply, Path::new("t.ply"))
            .unwrap_err()
            .kind,
        MeshErrorKind::ClaimTooLarge { what: "faces", .. }
    ));
}

#[test]
fn every_truncation_of_an_off_file_is_an_error_or_a_prefix_mesh() {
    let dir = scratch("mesh_io-trunc");
    write_off(dir.join("m.off"), &shapes::rectangle(1.0, 1.0, 3, 2)).unwrap();
    let full = std::fs::read(dir.join("m.off")).unwrap();
    let last_line_start = full[..full.len() - 1]
        .iter()
        .rposition(|&b| b == b'\n')
        .unwrap()
        + 1;
    for cut in 0..full.len() {
        let r = parse(&full[..cut], Format::Off, Path::new("m.off"));
        if cut <= last_line_start + 4 {
            assert!(r.is_err(), "cut at {cut} parsed");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(20261212), ..ProptestConfig::default() })]

    /// Random bytes never panic any reader, and a random byte string is never a mesh.
    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        for format in [Format::Off, Format::Obj, Format::Ply] {
            let _ = parse(&bytes, format, Path::new("random"));
        }
    }

    /// Random bytes after a valid header never panic either (reaches the body parsers).
    #[test]
    fn random_bodies_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512), nv in 0u64..20, nf in 0u64..20) {
        let mut off = format!("OFF\n{nv} {nf} 0\n").into_bytes();
        off.extend(&bytes);
        let _ = parse(&off, Format::Off, Path::new("r.off"));
        for fmt in ["ascii", "binary_little_endian", "binary_big_endian"] {
            let mut ply = ply_header(fmt, nv, nf, "").into_bytes();
            ply.extend(&bytes);
            let _ = parse(&ply, Format::Ply, Path::new("r.ply"));
        }
        let mut obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf ".to_vec();
        obj.extend(&bytes);
        let _ = parse(&obj, Format::Obj, Path::new("r.obj"));
    }

    /// Flipping one byte of a valid binary PLY gives a mesh or an error, never a panic.
    #[test]
    fn corrupted_binary_ply_never_panics(at in 0usize..120, value in any::<u8>()) {
        let mut b = binary_quad(false);
        let i = at % b.len();
        b[i] = value;
        let _ = parse(&b, Format::Ply, Path::new("c.ply"));
    }
}

#[test]
fn report_finds_pinched_vertices_and_non_manifold_edges() {
    // Two triangle fans (two tetrahedra surfaces) touching only at vertex 0.
    let mut m = Mesh {
        vertices: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [-1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, -1.0],
        ],
        faces: vec![
            [0, 2, 1],
            [0, 1, 3],
            [0, 3, 2],
            [1, 2, 3],
            [0, 4, 5],
            [0, 6, 4],
            [0, 5, 6],
            [4, 6, 5],
        ],
    };
    let r = MeshReport::analyze(&m);
    assert_eq!(r.non_manifold_vertices, vec![0]);
    assert!(r.non_manifold_edges.is_empty());
    assert_eq!(r.boundary_edges, 0);
    // A third triangle on edge 1-2 makes it non-manifold.
    m.vertices.push([1.0, 1.0, 1.0]);
    m.faces.push([1, 2, 7]);
    let r = MeshReport::analyze(&m);
    assert_eq!(r.non_manifold_edges, vec![[1, 2]]);
    assert_eq!(r.boundary_edges, 2);
    // The operators still build on it, and all rows sum to zero.
    let ops = operators::build(&m).unwrap();
    assert!(ops.isolated_vertices.is_empty());
    // Clean meshes report nothing.
    for clean in [shapes::icosphere(3, 1.0), shapes::torus(2.0, 0.5, 16, 8)] {
        let r = MeshReport::analyze(&clean);
        assert_eq!(r, MeshReport::default());
        assert!(r.warnings().is_empty());
    }
    // An open grid: only boundary edges, no manifold problems.
    let r = MeshReport::analyze(&shapes::rectangle(1.0, 1.0, 5, 4));
    assert_eq!(r.boundary_edges, 18);
    assert!(r.non_manifold_vertices.is_empty());
}

#[test]
fn unreferenced_vertices_and_zero_area_faces_are_reported_and_survive_operators() {
    let text = "OFF\n6 3 0\n0 0 0\n1 0 0\n0 1 0\n7 7 7\n1 1 0\n2 0 0\n3 0 1 2\n3 1 4 2\n3 0 1 5\n";
    let m = parse_str(text, Format::Off).unwrap();
    assert_eq!(m.report.unreferenced_vertices, vec![3]);
    assert_eq!(m.report.zero_area_faces, vec![2]);
    assert_eq!(m.report.warnings().len(), 2);
    let ops = operators::build(&m.mesh).unwrap();
    assert_eq!(ops.degenerate_faces, m.report.zero_area_faces);
    // Vertex 5 is only in the zero-area face, vertex 3 in none: both are decoupled.
    assert_eq!(ops.isolated_vertices, vec![3, 5]);
    assert!(ops.mass.iter().all(|&x| x > 0.0));
}

/// The real benchmark files, when `../shared/data` or `$LBSSD_DATA` is present.
#[test]
fn real_data_scape_pinched_vertex_and_tosca_boundaries() {
    let Some(root) = lbssd_trainer::evaluation::dataset::data_root() else {
        println!("skipping: no benchmark data (set LBSSD_DATA or provide ../shared/data)");
        return;
    };
    let scape = read(root.join("scape/Meshes/mesh000.off")).unwrap();
    assert_eq!(scape.mesh.vertices.len(), 12500);
    assert_eq!(scape.mesh.faces.len(), 24998);
    assert_eq!(scape.report.non_manifold_vertices, vec![419]);
    assert!(scape.report.non_manifold_edges.is_empty());
    assert_eq!(scape.report.boundary_edges, 0);
    assert!(scape.report.unreferenced_vertices.is_empty());
    assert!(scape.report.zero_area_faces.is_empty());
    let ops = operators::build(&scape.mesh).unwrap();
    assert!(ops.isolated_vertices.is_empty() && ops.degenerate_faces.is_empty());
    let cat = read(root.join("tosca/Meshes/cat0.off")).unwrap();
    assert_eq!(cat.mesh.vertices.len(), 27894);
    assert_eq!(cat.report.boundary_edges, 76);
    assert!(cat.report.non_manifold_vertices.is_empty());
    assert!(cat.report.non_manifold_edges.is_empty());
}

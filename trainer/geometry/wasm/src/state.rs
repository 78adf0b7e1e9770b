//! The state behind the exports: buffers JS writes into, parsed shapes with their spectra, and
//! the last error. Plain safe Rust, tested on the host; `lib.rs` only forwards to it.

use lbssd_geometry::eigen::EigenParams;
use lbssd_geometry::mesh::{parse_named, Mesh};
use lbssd_geometry::refine::mapping::{
    correspond, signs_from_bytes, CorrespondParams, MapShape, Start,
};
use lbssd_geometry::refine::zoomout::{ZoomOutParams, BROWSER_SAMPLES};
use lbssd_geometry::spectrum::SpectrumRecord;
use std::collections::BTreeMap;
use std::path::Path;

/// The largest mesh (vertices) the browser accepts: 60,000. Above it the eigensolver's memory
/// (about `8·n·(2.6k + 96)` bytes of Krylov basis, 410 MB for `k = 300`) and time (minutes)
/// stop being reasonable for a page; SCAPE (12,500) and TOSCA (up to 52,565) fit. The CLI has no
/// such limit.
pub const MAX_VERTICES: usize = 60_000;

/// The largest file (bytes) the browser parses: 256 MiB (the CLI's limit is 4 GiB).
pub const MAX_FILE_BYTES: usize = 256 << 20;

/// A statistic of a computed spectrum ([`State::spectrum_stat`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stat {
    /// 0: the largest relative residual of the returned pairs.
    MaxResidual,
    /// 1: `max |ΦᵀMΦ − I|`.
    Orthogonality,
    /// 2: thick restarts of the run that produced the pairs.
    Restarts,
    /// 3: Krylov basis size (0 for the dense path).
    Basis,
    /// 4: power of the Lanczos operator (0 for the dense path).
    Power,
    /// 5: operator columns applied.
    OperatorColumns,
    /// 6: the unit-area scale `s` (`x_unit = s·x`).
    AreaScale,
    /// 7: the shift σ of the run that produced the pairs.
    Shift,
}

impl Stat {
    /// The statistic with export code `code`.
    pub fn from_code(code: u32) -> Option<Stat> {
        Some(match code {
            0 => Stat::MaxResidual,
            1 => Stat::Orthogonality,
            2 => Stat::Restarts,
            3 => Stat::Basis,
            4 => Stat::Power,
            5 => Stat::OperatorColumns,
            6 => Stat::AreaScale,
            7 => Stat::Shift,
            _ => return None,
        })
    }
}

/// A computed spectrum, in the layouts the exports hand out, and in full (the refinement's
/// `f64` eigenvectors).
#[derive(Debug)]
struct Spec {
    record: SpectrumRecord,
    rows: Vec<f32>,
    stats: [f64; 8],
}

/// A map's orientation statistic ([`State::map_stat`]), the shares of
/// [`lbssd_geometry::refine::MapOrientation`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapStat {
    /// 0: share of A's area whose mapped triangles keep their orientation.
    Preserved,
    /// 1: share turned over.
    Reversed,
    /// 2: share whose mapped triangles are degenerate.
    Degenerate,
    /// 3: 1 when the map turns more of A over than it keeps (a mirror map), else 0.
    Mirrored,
}

impl MapStat {
    /// The statistic with export code `code`.
    pub fn from_code(code: u32) -> Option<MapStat> {
        Some(match code {
            0 => MapStat::Preserved,
            1 => MapStat::Reversed,
            2 => MapStat::Degenerate,
            3 => MapStat::Mirrored,
            _ => return None,
        })
    }
}

/// A computed correspondence `A → B` ([`State::correspond`]).
#[derive(Debug)]
struct MapResult {
    /// The refined map, one index into B per vertex of A.
    map: Vec<u32>,
    /// The initial map (codes and the orientation cue), before ZoomOut.
    initial: Vec<u32>,
    /// [`MapStat`] values in code order.
    stats: [f64; 4],
}

/// A parsed mesh.
#[derive(Debug)]
struct Shape {
    mesh: Mesh,
    positions: Vec<f32>,
    faces: Vec<u32>,
    warnings: String,
    name: String,
    spectrum: Option<Spec>,
}

/// Everything the module holds.
#[derive(Debug, Default)]
pub struct State {
    /// Buffers by address: the bytes JS writes (file contents, names), at least one byte of
    /// storage each so that every live buffer has its own address.
    buffers: BTreeMap<usize, (Vec<u8>, usize)>,
    shapes: BTreeMap<i32, Shape>,
    maps: BTreeMap<i32, MapResult>,
    next_handle: i32,
    /// The last error's message, empty after a success.
    pub error: String,
}

/// The message of an error and its sources joined by `": "`, each cause only once: what the
/// `lbssd` binary prints after `lbssd: error: ` (`lbssd_trainer::cli::error::message`).
pub fn chain_message(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = String::new();
    let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(c) = cause {
        let text = c.to_string();
        if !out.contains(&text) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&text);
        }
        cause = c.source();
    }
    out
}

impl State {
    fn fail<T>(&mut self, message: String) -> Option<T> {
        self.error = message;
        None
    }

    fn ok<T>(&mut self, v: T) -> Option<T> {
        self.error.clear();
        Some(v)
    }

    /// A zero-filled buffer of `bytes` bytes (byte-aligned: it holds bytes only); its address.
    pub fn alloc(&mut self, bytes: usize) -> Option<usize> {
        let mut v: Vec<u8> = Vec::new();
        if v.try_reserve_exact(bytes.max(1)).is_err() {
            return self.fail(format!("out of memory: cannot allocate {bytes} bytes"));
        }
        v.resize(bytes.max(1), 0);
        let addr = v.as_ptr() as usize;
        self.buffers.insert(addr, (v, bytes));
        self.ok(addr)
    }

    /// Frees the buffer at `addr`.
    pub fn free(&mut self, addr: usize) -> Option<()> {
        if self.buffers.remove(&addr).is_none() {
            return self.fail(format!("address {addr} is not a live buffer"));
        }
        self.ok(())
    }

    /// Live buffers plus shapes plus maps.
    pub fn live(&self) -> usize {
        self.buffers.len() + self.shapes.len() + self.maps.len()
    }

    /// A fresh handle (≥ 1) for a shape or a map.
    fn handle(&mut self) -> i32 {
        self.next_handle = self.next_handle.checked_add(1).unwrap_or(1);
        self.next_handle
    }

    /// The first `len` bytes of the live buffer at `addr`.
    fn bytes(&self, (addr, len): (usize, usize)) -> Result<&[u8], String> {
        let (v, size) = self
            .buffers
            .get(&addr)
            .ok_or_else(|| format!("address {addr} is not a live buffer"))?;
        if len > *size {
            return Err(format!("{len} bytes asked of a {size}-byte buffer"));
        }
        Ok(&v[..len])
    }

    /// Parses a mesh file's bytes (buffer `data`) named by the UTF-8 text in buffer `name`.
    pub fn mesh_parse(&mut self, data: (usize, usize), name: (usize, usize)) -> Option<i32> {
        let parsed = (|| -> Result<Shape, String> {
            let name = std::str::from_utf8(self.bytes(name)?)
                .map_err(|_| "the file name is not UTF-8".to_string())?
                .to_string();
            let bytes = self.bytes(data)?;
            if bytes.len() > MAX_FILE_BYTES {
                return Err(format!(
                    "{name}: file is {} bytes, larger than this page's limit of {} MiB (the lbssd command line reads up to 4 GiB)",
                    bytes.len(),
                    MAX_FILE_BYTES >> 20
                ));
            }
            let loaded = parse_named(bytes, Path::new(&name)).map_err(|e| chain_message(&e))?;
            let n = loaded.mesh.vertices.len();
            if n > MAX_VERTICES {
                return Err(format!(
                    "{name}: {n} vertices is more than this page's limit of {MAX_VERTICES} vertices (the lbssd command line has no limit)"
                ));
            }
            let warnings = loaded
                .report
                .warnings()
                .into_iter()
                .map(|w| w.to_string())
                .collect::<Vec<_>>()
                .join("\n");
            Ok(Shape {
                positions: loaded
                    .mesh
                    .vertices
                    .iter()
                    .flat_map(|p| p.map(|x| x as f32))
                    .collect(),
                faces: loaded.mesh.faces.iter().flatten().copied().collect(),
                mesh: loaded.mesh,
                warnings,
                name,
                spectrum: None,
            })
        })();
        match parsed {
            Ok(shape) => {
                let h = self.handle();
                self.shapes.insert(h, shape);
                self.ok(h)
            }
            Err(e) => self.fail(e),
        }
    }

    fn shape(&mut self, h: i32) -> Option<&Shape> {
        if !self.shapes.contains_key(&h) {
            return self.fail(format!("{h} is not a live shape handle"));
        }
        self.error.clear();
        self.shapes.get(&h)
    }

    /// Vertices (`what` = 0) or faces (1).
    pub fn mesh_count(&mut self, h: i32, what: u32) -> Option<usize> {
        let s = self.shape(h)?;
        let c = match what {
            0 => s.mesh.vertices.len(),
            1 => s.mesh.faces.len(),
            _ => return self.fail(format!("mesh count {what} is not 0 or 1")),
        };
        Some(c)
    }

    /// Address of the positions.
    pub fn mesh_positions(&mut self, h: i32) -> Option<usize> {
        Some(self.shape(h)?.positions.as_ptr() as usize)
    }

    /// Address of the faces.
    pub fn mesh_faces(&mut self, h: i32) -> Option<usize> {
        Some(self.shape(h)?.faces.as_ptr() as usize)
    }

    /// Address and length of the warnings text.
    pub fn warnings(&mut self, h: i32) -> Option<(usize, usize)> {
        let w = &self.shape(h)?.warnings;
        Some((w.as_ptr() as usize, w.len()))
    }

    /// The mesh checksum.
    pub fn checksum(&mut self, h: i32) -> Option<u64> {
        Some(lbssd_geometry::spectrum::mesh_checksum(
            &self.shape(h)?.mesh,
        ))
    }

    /// Operators and the `k` smallest eigenpairs, as `lbssd spectrum -k K` computes them.
    pub fn spectrum(&mut self, h: i32, k: usize) -> Option<()> {
        let shape = self.shape(h)?;
        let params = EigenParams {
            k,
            ..EigenParams::default()
        };
        match lbssd_geometry::spectrum::compute(&shape.mesh, &params) {
            Ok(c) => {
                let r = &c.record;
                let n = r.vectors.nrows();
                let mut rows = Vec::with_capacity(n * k);
                for v in 0..n {
                    rows.extend((0..k).map(|j| r.vectors[(v, j)] as f32));
                }
                let stats = [
                    r.max_residual,
                    r.orthogonality_error,
                    c.stats.restarts as f64,
                    c.stats.subspace_dim as f64,
                    c.stats.power as f64,
                    c.stats.operator_columns as f64,
                    c.operators.area_scale,
                    c.stats.shift,
                ];
                let spec = Spec {
                    record: c.record,
                    rows,
                    stats,
                };
                if let Some(s) = self.shapes.get_mut(&h) {
                    s.spectrum = Some(spec);
                }
                self.ok(())
            }
            Err(e) => {
                let name = shape.name.clone();
                self.fail(format!("{name}: {}", chain_message(&e)))
            }
        }
    }

    fn spec(&mut self, h: i32) -> Option<&Spec> {
        if self.shape(h)?.spectrum.is_none() {
            return self.fail(format!("shape {h} has no spectrum yet"));
        }
        self.shapes.get(&h).and_then(|s| s.spectrum.as_ref())
    }

    /// Address of the eigenvalues.
    pub fn spectrum_values(&mut self, h: i32) -> Option<usize> {
        Some(self.spec(h)?.record.values.as_ptr() as usize)
    }

    /// Address of the rows.
    pub fn spectrum_rows(&mut self, h: i32) -> Option<usize> {
        Some(self.spec(h)?.rows.as_ptr() as usize)
    }

    /// A statistic of the spectrum.
    pub fn spectrum_stat(&mut self, h: i32, what: Stat) -> Option<f64> {
        Some(self.spec(h)?.stats[what as usize])
    }

    /// The correspondence `A → B` of shapes `a` and `b` (both with a spectrum), exactly as
    /// `lbssd correspond A B --model M` computes it from their codes: `codes_a` / `codes_b` are
    /// buffers of `bits / 8` bytes per vertex in the core's serialised order (what
    /// `web/lbssd.mjs`'s `encode` returns), `cue` the orientation cue (`lbssd correspond`'s
    /// default; `false` is `--no-orientation`). The defaults otherwise
    /// ([`CorrespondParams::default`]: ZoomOut 20 → 120 step 5, orthogonal projection), except
    /// that the iterations run on [`BROWSER_SAMPLES`] farthest points of A rather than on every
    /// vertex (one thread; `lbssd correspond --samples 2000` gives the same map), so both spectra need [`CorrespondParams::eigenpairs`] eigenpairs. With the
    /// cue, a mesh whose faces are not consistently oriented is refused with the CLI's message
    /// (`NAME: faces are not consistently oriented: …; \`lbssd correspond --no-orientation\` runs
    /// without the cue`), A checked first. Returns a map handle.
    pub fn correspond(
        &mut self,
        (a, b): (i32, i32),
        codes: [(usize, usize); 2],
        bits: usize,
        cue: bool,
    ) -> Option<i32> {
        let computed = (|| -> Result<MapResult, String> {
            let shape = |h: i32| -> Result<(&Shape, &Spec), String> {
                let s = self
                    .shapes
                    .get(&h)
                    .ok_or_else(|| format!("{h} is not a live shape handle"))?;
                let spec = s
                    .spectrum
                    .as_ref()
                    .ok_or_else(|| format!("shape {h} has no spectrum yet"))?;
                Ok((s, spec))
            };
            let ((sa, pa), (sb, pb)) = (shape(a)?, shape(b)?);
            fn map_shape<'s>(s: &'s Shape, p: &'s Spec) -> Result<MapShape<'s>, String> {
                MapShape::new(&s.mesh, &p.record.values, p.record.vectors.as_ref())
                    .map_err(|e| format!("{}: {}", s.name, chain_message(&e)))
            }
            let (ma, mb) = (map_shape(sa, pa)?, map_shape(sb, pb)?);
            let params = CorrespondParams {
                cue: if cue {
                    CorrespondParams::default().cue
                } else {
                    None
                },
                refine: Some(ZoomOutParams {
                    samples: BROWSER_SAMPLES,
                    ..ZoomOutParams::default()
                }),
                ..CorrespondParams::default()
            };
            if params.cue.is_some() {
                for (m, s) in [(&ma, sa), (&mb, sb)] {
                    m.orientation.require_consistent().map_err(|e| {
                        format!(
                            "{}: {e}; `lbssd correspond --no-orientation` runs without the cue",
                            s.name
                        )
                    })?;
                }
            }
            let signs = |c: (usize, usize), s: &Shape| -> Result<_, String> {
                let bytes = self.bytes(c)?;
                signs_from_bytes(bytes, bits, s.mesh.vertices.len())
                    .map_err(|e| format!("{}: codes: {}", s.name, chain_message(&e)))
            };
            let (ca, cb) = (signs(codes[0], sa)?, signs(codes[1], sb)?);
            let r = correspond(
                &ma,
                &mb,
                Start::Signs(ca.as_ref()),
                Start::Signs(cb.as_ref()),
                &params,
            )
            .map_err(|e| format!("{}: {}", sa.name, chain_message(&e)))?;
            let o = r.orientation;
            Ok(MapResult {
                map: r.map,
                initial: r.initial,
                stats: [
                    o.preserved,
                    o.reversed,
                    o.degenerate,
                    f64::from(u8::from(o.is_mirrored())),
                ],
            })
        })();
        match computed {
            Ok(m) => {
                let h = self.handle();
                self.maps.insert(h, m);
                self.ok(h)
            }
            Err(e) => self.fail(e),
        }
    }

    fn map(&mut self, h: i32) -> Option<&MapResult> {
        if !self.maps.contains_key(&h) {
            return self.fail(format!("{h} is not a live map handle"));
        }
        self.error.clear();
        self.maps.get(&h)
    }

    /// A map's length (vertices of A).
    pub fn map_len(&mut self, h: i32) -> Option<usize> {
        Some(self.map(h)?.map.len())
    }

    /// Address of a map's `u32` entries: the refined map (`which` = 0) or the initial one (1).
    pub fn map_entries(&mut self, h: i32, which: u32) -> Option<usize> {
        let m = self.map(h)?;
        let addr = match which {
            0 => m.map.as_ptr() as usize,
            1 => m.initial.as_ptr() as usize,
            _ => return self.fail(format!("map entries {which} is not 0 or 1")),
        };
        Some(addr)
    }

    /// A map's orientation statistic.
    pub fn map_stat(&mut self, h: i32, what: MapStat) -> Option<f64> {
        Some(self.map(h)?.stats[what as usize])
    }

    /// Drops a shape or a map.
    pub fn release(&mut self, h: i32) -> Option<()> {
        if self.shapes.remove(&h).is_none() && self.maps.remove(&h).is_none() {
            return self.fail(format!("{h} is not a live handle"));
        }
        self.ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn put(s: &mut State, bytes: &[u8]) -> (usize, usize) {
        let a = s.alloc(bytes.len()).unwrap();
        s.buffers.get_mut(&a).unwrap().0[..bytes.len()].copy_from_slice(bytes);
        (a, bytes.len())
    }

    #[test]
    fn parse_errors_are_the_cli_messages_and_leave_nothing_behind() {
        let mut s = State::default();
        let bad = put(&mut s, b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n");
        let name = put(&mut s, b"bad.off");
        assert_eq!(s.mesh_parse(bad, name), None);
        assert_eq!(
            s.error,
            "bad.off: line 6: vertex index 5 is out of range (the mesh has 3 vertices)"
        );
        let unknown = put(&mut s, b"hello");
        let uname = put(&mut s, b"notes.txt");
        assert_eq!(s.mesh_parse(unknown, uname), None);
        assert_eq!(
            s.error,
            "notes.txt: unknown mesh format (expected .off, .obj or .ply)"
        );
        assert_eq!(s.shapes.len(), 0);
        // A length past the buffer is refused, not read.
        assert_eq!(s.mesh_parse((bad.0, bad.1 + 1), name), None);
        assert!(s.error.contains("bytes asked of a"), "{}", s.error);
        for a in [bad.0, name.0, unknown.0, uname.0] {
            s.free(a).unwrap();
        }
        assert_eq!(s.live(), 0);
        assert_eq!(s.free(bad.0), None);
    }

    #[test]
    fn spectrum_equals_the_crate_sequential_solve() {
        let mesh = lbssd_geometry::shapes::icosphere(2, 1.0);
        let mut text = Vec::new();
        lbssd_geometry::mesh::write_off_to(&mut text, &mesh).unwrap();
        let mut s = State::default();
        let data = put(&mut s, &text);
        let name = put(&mut s, b"ico.off");
        let h = s.mesh_parse(data, name).unwrap();
        assert_eq!(s.mesh_count(h, 0), Some(162));
        assert_eq!(s.spectrum_values(h), None);
        s.spectrum(h, 20).unwrap();
        // The mesh as written and read back (the OFF text rounds coordinates).
        let read = parse_named(&text, Path::new("ico.off")).unwrap().mesh;
        let expect = lbssd_geometry::spectrum::compute(
            &read,
            &EigenParams {
                k: 20,
                ..EigenParams::default()
            },
        )
        .unwrap();
        let spec = s.shapes[&h].spectrum.as_ref().unwrap();
        assert_eq!(spec.record.values, expect.record.values);
        assert_eq!(spec.rows.len(), 162 * 20);
        assert_eq!(spec.rows[5 * 20 + 3], expect.record.vectors[(5, 3)] as f32);
        assert_eq!(
            s.spectrum_stat(h, Stat::MaxResidual),
            Some(expect.record.max_residual)
        );
        assert_eq!(
            s.checksum(h),
            Some(lbssd_geometry::spectrum::mesh_checksum(&read))
        );
        // k ≥ n is the solver's error, named by file.
        assert_eq!(s.spectrum(h, 500), None);
        assert!(
            s.error.starts_with("ico.off: eigensolver: asked for 500"),
            "{}",
            s.error
        );
        s.release(h).unwrap();
        assert_eq!(s.release(h), None);
    }

    #[test]
    fn correspond_is_the_geometry_pipeline_and_refuses_like_the_cli() {
        let mesh = lbssd_geometry::shapes::icosphere(2, 1.0);
        let mut text = Vec::new();
        lbssd_geometry::mesh::write_off_to(&mut text, &mesh).unwrap();
        let mut s = State::default();
        let data = put(&mut s, &text);
        let name = put(&mut s, b"ico.off");
        let h = s.mesh_parse(data, name).unwrap();
        let k = CorrespondParams::default().eigenpairs(100);
        assert_eq!(k, 120);
        // Codes (16 bits) from a deterministic pattern; A and B the same shape.
        let n = 162;
        let bytes: Vec<u8> = (0..2 * n).map(|i| (i * 37 % 251) as u8).collect();
        let codes = put(&mut s, &bytes);
        // No spectrum yet.
        assert_eq!(s.correspond((h, h), [codes, codes], 16, true), None);
        assert_eq!(s.error, format!("shape {h} has no spectrum yet"));
        s.spectrum(h, k).unwrap();
        let m = s.correspond((h, h), [codes, codes], 16, true).unwrap();
        // What the geometry crate computes from the same inputs.
        let read = parse_named(&text, Path::new("ico.off")).unwrap().mesh;
        let spec = &s.shapes[&h].spectrum.as_ref().unwrap().record;
        let ms = MapShape::new(&read, &spec.values, spec.vectors.as_ref()).unwrap();
        let signs = signs_from_bytes(&bytes, 16, n).unwrap();
        let want = correspond(
            &ms,
            &ms,
            Start::Signs(signs.as_ref()),
            Start::Signs(signs.as_ref()),
            &CorrespondParams::default(),
        )
        .unwrap();
        assert_eq!(s.map_len(m), Some(n));
        assert_eq!(s.maps[&m].map, want.map);
        assert_eq!(s.maps[&m].initial, want.initial);
        assert_eq!(
            s.map_stat(m, MapStat::Preserved),
            Some(want.orientation.preserved)
        );
        assert_eq!(s.map_stat(m, MapStat::Mirrored), Some(0.0));
        assert_eq!(s.map_entries(m, 2), None);
        // Codes of the wrong size name the file.
        let short = (codes.0, codes.1 - 1);
        assert_eq!(s.correspond((h, h), [short, codes], 16, true), None);
        assert_eq!(
            s.error,
            "ico.off: codes: code bytes: expected 324, found 323"
        );
        // One face turned over: the CLI's message, naming the file.
        let mut flipped = read.clone();
        flipped.faces[3].swap(1, 2);
        let mut ftext = Vec::new();
        lbssd_geometry::mesh::write_off_to(&mut ftext, &flipped).unwrap();
        let fdata = put(&mut s, &ftext);
        let fname = put(&mut s, b"flip.off");
        let f = s.mesh_parse(fdata, fname).unwrap();
        s.spectrum(f, k).unwrap();
        assert_eq!(s.correspond((h, f), [codes, codes], 16, true), None);
        let e = lbssd_geometry::refine::check_orientation(&flipped)
            .require_consistent()
            .unwrap_err();
        assert_eq!(
            s.error,
            format!("flip.off: {e}; `lbssd correspond --no-orientation` runs without the cue")
        );
        // Without the cue it runs.
        let g = s.correspond((h, f), [codes, codes], 16, false).unwrap();
        for x in [m, g, h, f] {
            s.release(x).unwrap();
        }
        for a in [data.0, name.0, codes.0, fdata.0, fname.0] {
            s.free(a).unwrap();
        }
        assert_eq!(s.live(), 0);
    }

    #[test]
    fn meshes_over_the_limit_are_refused_naming_it() {
        let mut text = format!("OFF\n{} 1 0\n", MAX_VERTICES + 1);
        for i in 0..=MAX_VERTICES {
            text.push_str(&format!("{i} 0 {}\n", i % 2));
        }
        text.push_str("3 0 1 2\n");
        let mut s = State::default();
        let data = put(&mut s, text.as_bytes());
        let name = put(&mut s, b"big.off");
        assert_eq!(s.mesh_parse(data, name), None);
        assert_eq!(
            s.error,
            "big.off: 60001 vertices is more than this page's limit of 60000 vertices (the lbssd command line has no limit)"
        );
    }
}

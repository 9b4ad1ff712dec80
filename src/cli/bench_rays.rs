//! `kiri bench-rays`: closest-hit throughput of the surface BVH on incoherent rays over a large
//! mesh, its build time and memory. The mesh is a subdivided icosphere displaced by a few
//! octaves of smooth noise (generated here, or read from a binary PLY), the rays have origins
//! uniform in the mesh's bounds and uniform directions (generated from a seed, or read from a
//! `.npy` of float32 rows `ox oy oz dx dy dz`), so that `tools/rays_vs_mitsuba.py` can trace
//! exactly the same rays with Embree through Mitsuba 3.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use glam::Vec3;
use rayon::prelude::*;

use crate::geometry::Ray;
use crate::sampler::Sampler;
use crate::sampling::sample_uniform_sphere;
use crate::shape::icosphere::{Displacement, MAX_SUBDIVISIONS, icosphere};
use crate::shape::{PlacedShape, Shape, Shapes, Transform, TriangleMesh};

/// Arguments of `kiri bench-rays`.
#[derive(Debug, Args)]
pub struct BenchRaysArgs {
    /// Subdivision levels of the generated icosphere (20·4^L triangles; 8 gives 1.3 M; at most 10).
    #[arg(long, default_value_t = 8)]
    pub levels: u32,
    /// Read the mesh from this binary little-endian PLY instead of generating it.
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    /// Read the rays from this .npy (float32, shape N × 6: origin, direction) instead of
    /// generating them.
    #[arg(long)]
    pub rays: Option<PathBuf>,
    /// Number of generated rays.
    #[arg(long, default_value_t = 1_000_000)]
    pub count: usize,
    /// Seed of the generated rays.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Threads tracing (0: all cores).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Timed passes over the rays; the fastest is reported.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Write the hit distances (float32, +inf for a miss) to this .npy, for comparisons.
    #[arg(long)]
    pub write_t: Option<PathBuf>,
}

/// The benchmark's mesh: the icosphere subdivided `levels` times and displaced radially by
/// smooth noise of relative amplitude 0.1 (reproducible from `seed`).
pub fn displaced_icosphere(levels: u32, seed: u64) -> TriangleMesh {
    icosphere(levels, Some(Displacement { amplitude: 0.1, frequency: 3.0, seed }))
}

/// `n` rays with origins uniform in the box `[lo, hi]` and uniform directions, from `seed`.
pub fn incoherent_rays(lo: Vec3, hi: Vec3, n: usize, seed: u64) -> Vec<Ray> {
    (0..n)
        .map(|i| {
            let mut s = Sampler::new(seed, i as u64, 0);
            let o = lo + (hi - lo) * Vec3::new(s.next_f32(), s.next_f32(), s.next_f32());
            Ray::new(o, sample_uniform_sphere(s.next_2d()))
        })
        .collect()
}

/// Sizes in bytes of the PLY scalar types.
fn ply_size(ty: &str) -> Option<usize> {
    Some(match ty {
        "char" | "uchar" | "int8" | "uint8" => 1,
        "short" | "ushort" | "int16" | "uint16" => 2,
        "int" | "uint" | "int32" | "uint32" | "float" | "float32" => 4,
        "double" | "float64" => 8,
        _ => return None,
    })
}

/// Reads one little-endian scalar of PLY type `ty` as f64.
fn ply_scalar(b: &[u8], ty: &str) -> f64 {
    match ty {
        "char" | "int8" => b[0] as i8 as f64,
        "uchar" | "uint8" => b[0] as f64,
        "short" | "int16" => i16::from_le_bytes([b[0], b[1]]) as f64,
        "ushort" | "uint16" => u16::from_le_bytes([b[0], b[1]]) as f64,
        "int" | "int32" => i32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
        "uint" | "uint32" => u32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
        "float" | "float32" => f32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
        _ => f64::from_le_bytes(b[..8].try_into().unwrap()),
    }
}

/// A minimal reader of binary little-endian PLY meshes (vertex x, y, z; faces as index lists,
/// fan-triangulated), enough for the benchmark's files.
pub fn read_ply(path: &Path) -> Result<TriangleMesh> {
    let data = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let end = data.windows(11).position(|w| w == b"end_header\n").context("no end_header")? + 11;
    let header = std::str::from_utf8(&data[..end]).context("PLY header is not text")?;
    if !header.contains("format binary_little_endian") {
        bail!("only binary little-endian PLY is supported");
    }
    // Elements in order, each with its properties: (name, scalar type) or a list.
    enum Prop {
        Scalar(String, String),
        List(String, String),
    }
    let mut elements: Vec<(String, usize, Vec<Prop>)> = Vec::new();
    for line in header.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            ["element", name, n] => elements.push((name.to_string(), n.parse()?, Vec::new())),
            ["property", "list", count, item, _name] => elements
                .last_mut()
                .context("property before element")?
                .2
                .push(Prop::List(count.to_string(), item.to_string())),
            ["property", ty, name] => elements
                .last_mut()
                .context("property before element")?
                .2
                .push(Prop::Scalar(ty.to_string(), name.to_string())),
            _ => {}
        }
    }
    let mut at = end;
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let take = |at: &mut usize, n: usize| -> Result<&[u8]> {
        let s = data.get(*at..*at + n).context("PLY body is truncated")?;
        *at += n;
        Ok(s)
    };
    for (name, n, props) in &elements {
        for _ in 0..*n {
            let mut xyz = [0.0f32; 3];
            for p in props {
                match p {
                    Prop::Scalar(ty, pname) => {
                        let size = ply_size(ty).with_context(|| format!("unknown PLY type {ty}"))?;
                        let v = ply_scalar(take(&mut at, size)?, ty);
                        match pname.as_str() {
                            "x" => xyz[0] = v as f32,
                            "y" => xyz[1] = v as f32,
                            "z" => xyz[2] = v as f32,
                            _ => {}
                        }
                    }
                    Prop::List(count_ty, item_ty) => {
                        let cs = ply_size(count_ty).context("unknown PLY list count type")?;
                        let k = ply_scalar(take(&mut at, cs)?, count_ty) as usize;
                        let is = ply_size(item_ty).context("unknown PLY list item type")?;
                        let idx: Vec<u32> = (0..k)
                            .map(|_| take(&mut at, is).map(|b| ply_scalar(b, item_ty) as u32))
                            .collect::<Result<_>>()?;
                        if name == "face" {
                            for j in 1..k.saturating_sub(1) {
                                triangles.push([idx[0], idx[j], idx[j + 1]]);
                            }
                        }
                    }
                }
            }
            if name == "vertex" {
                positions.push(Vec3::from_array(xyz));
            }
        }
    }
    if triangles.iter().flatten().any(|&i| i as usize >= positions.len()) {
        bail!("PLY face index out of range");
    }
    Ok(TriangleMesh { positions, normals: None, uvs: None, triangles })
}

/// Reads rays from a `.npy` of float32 with shape (N, 6), C order.
pub fn read_rays(path: &Path) -> Result<Vec<Ray>> {
    let data = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    if data.len() < 10 || &data[..6] != b"\x93NUMPY" {
        bail!("{} is not a .npy file", path.display());
    }
    let (header_len, start) = if data[6] == 1 {
        (u16::from_le_bytes([data[8], data[9]]) as usize, 10)
    } else {
        (u32::from_le_bytes(data[8..12].try_into()?) as usize, 12)
    };
    let header = std::str::from_utf8(&data[start..start + header_len])?;
    if !header.contains("'<f4'") || header.contains("'fortran_order': True") || !header.contains(", 6)") {
        bail!("rays must be float32, C order, shape (N, 6); header {header}");
    }
    let body = &data[start + header_len..];
    let f: Vec<f32> = body.chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().unwrap())).collect();
    Ok(f.chunks_exact(6)
        .map(|r| Ray { o: Vec3::new(r[0], r[1], r[2]), d: Vec3::new(r[3], r[4], r[5]) })
        .collect())
}

/// Writes float32 values as a 1-D `.npy`.
fn write_npy(path: &Path, v: &[f32]) -> Result<()> {
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({},), }}", v.len());
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    for x in v {
        out.extend(x.to_le_bytes());
    }
    std::fs::write(path, out).with_context(|| format!("writing {}", path.display()))
}

/// Closest-hit distances of all rays (+∞ for a miss), on the current rayon pool.
pub fn trace(shapes: &Shapes, rays: &[Ray], parallel: bool) -> Vec<f32> {
    let one = |r: &Ray| shapes.intersect(r, 0.0, f32::INFINITY).map_or(f32::INFINITY, |h| h.t);
    if parallel {
        rays.par_iter().with_min_len(1024).map(one).collect()
    } else {
        rays.iter().map(one).collect()
    }
}

/// Runs `kiri bench-rays`.
pub fn run(args: BenchRaysArgs) -> Result<()> {
    if args.repeats == 0 {
        bail!("--repeats must be positive");
    }
    if args.mesh.is_none() && args.levels > MAX_SUBDIVISIONS {
        bail!("--levels must be at most {MAX_SUBDIVISIONS} (20·4^L triangles), not {}", args.levels);
    }
    let mesh = match &args.mesh {
        Some(path) => read_ply(path)?,
        None => displaced_icosphere(args.levels, 7),
    };
    let triangles = mesh.triangles.len();
    println!("mesh: {} triangles, {} vertices", triangles, mesh.positions.len());

    // Build.
    let start = Instant::now();
    let shapes = Shapes::build(vec![PlacedShape::new(Shape::Mesh(Arc::new(mesh)), Transform::IDENTITY)]);
    let build = start.elapsed().as_secs_f64();
    let bounds = shapes.bounds().context("the mesh is empty")?;
    println!(
        "build: {:.3} s ({} threads), {:.1} bytes/triangle ({:.1} MB)",
        build,
        rayon::current_num_threads(),
        shapes.bytes() as f64 / triangles as f64,
        shapes.bytes() as f64 / 1e6
    );

    let rays = match &args.rays {
        Some(path) => read_rays(path)?,
        None => incoherent_rays(bounds.min, bounds.max, args.count, args.seed),
    };
    let threads = if args.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        args.threads
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let mut best = f64::INFINITY;
    let mut ts = Vec::new();
    for _ in 0..args.repeats {
        let start = Instant::now();
        ts = if threads == 1 {
            trace(&shapes, &rays, false)
        } else {
            pool.install(|| trace(&shapes, &rays, true))
        };
        best = best.min(start.elapsed().as_secs_f64());
    }
    let hits: Vec<f64> = ts.iter().filter(|t| t.is_finite()).map(|&t| t as f64).collect();
    println!(
        "trace: {} rays, {} thread(s): {:.3} Mrays/s (best of {}), {:.2}% hit, mean hit t {:.6}",
        rays.len(),
        threads,
        rays.len() as f64 / best / 1e6,
        args.repeats,
        100.0 * hits.len() as f64 / rays.len().max(1) as f64,
        hits.iter().sum::<f64>() / hits.len().max(1) as f64
    );
    if let Some(path) = &args.write_t {
        write_npy(path, &ts)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_mesh_is_closed_and_its_rays_hit() {
        let mesh = displaced_icosphere(2, 7);
        assert_eq!(mesh.triangles.len(), 320);
        let shapes = Shapes::build(vec![PlacedShape::new(Shape::Mesh(Arc::new(mesh)), Transform::IDENTITY)]);
        let b = shapes.bounds().unwrap();
        let rays = incoherent_rays(b.min, b.max, 2000, 3);
        let ts = trace(&shapes, &rays, false);
        let hit = ts.iter().filter(|t| t.is_finite()).count();
        assert!(hit > 1000, "{hit}");
    }

    #[test]
    fn ply_and_npy_round_trip() {
        let dir = std::env::temp_dir().join(format!("kiri-bench-rays-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let ply = dir.join("m.ply");
        let mut body = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
        for p in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]] {
            for c in p {
                body.extend(c.to_le_bytes());
            }
        }
        body.push(4);
        for i in [0i32, 1, 2, 3] {
            body.extend(i.to_le_bytes());
        }
        std::fs::write(&ply, body).unwrap();
        let mesh = read_ply(&ply).unwrap();
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(mesh.positions[2], Vec3::new(1.0, 1.0, 0.0));
        let npy = dir.join("t.npy");
        write_npy(&npy, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        // A 1-D file is not a ray file.
        assert!(read_rays(&npy).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

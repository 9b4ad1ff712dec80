//! A bounding-volume hierarchy over boxes, built by binned SAH (Wald, "On fast Construction of
//! SAH-based Bounding Volume Hierarchies", 2007), and its closest-hit traversal. Both levels
//! of [`super::Shapes`] use it: the top level over placed shapes, the bottom level over one
//! mesh's triangles. It knows nothing of what the boxes bound: traversal hands leaf ranges
//! of the primitive order to a callback.
//!
//! The hierarchy is built binary and then collapsed into an 8-wide tree whose nodes hold their
//! children's boxes side by side, so one node visit tests eight boxes with 4-lane vector
//! arithmetic (glam's `Vec4`, SSE on x86-64).

use glam::{Vec3, Vec4};

use super::hit::gamma;
use crate::geometry::Aabb;

/// Bins per axis of the SAH sweep.
const BINS: usize = 16;
/// Cost of a node visit relative to one primitive test, in the SAH. A wide node visit is a
/// cache miss or two on large meshes, a triangle test a few dozen flops: measured on 1.3 M
/// triangles, 3 gives leaves of ~3 triangles and twice the rays/s of 0.5 (leaves of one); with
/// leaves of up to 8, 6 gives leaves of ~6 and 40 % fewer nodes than 3 at the same speed.
const TRAVERSAL_COST: f32 = 6.0;
/// Subtrees with more primitives than this are built in parallel.
const PARALLEL_THRESHOLD: usize = 16 * 1024;

/// A primitive while building: its box, centroid and index.
#[derive(Clone, Copy, Debug)]
struct BuildPrim {
    min: Vec3,
    max: Vec3,
    index: u32,
}

impl BuildPrim {
    #[inline]
    fn centroid(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
}

/// A node of the binary build tree.
#[derive(Clone, Debug)]
enum BuildNode {
    Leaf { min: Vec3, max: Vec3, first: u32, count: u32 },
    Inner { min: Vec3, max: Vec3, children: Box<[BuildNode; 2]> },
}

impl BuildNode {
    fn bounds(&self) -> (Vec3, Vec3) {
        match self {
            BuildNode::Leaf { min, max, .. } | BuildNode::Inner { min, max, .. } => (*min, *max),
        }
    }
}

/// Surface area of a box (half of it; only ratios matter).
#[inline]
fn half_area(min: Vec3, max: Vec3) -> f32 {
    let e = (max - min).max(Vec3::ZERO);
    e.x * e.y + e.y * e.z + e.z * e.x
}

/// Groups of four children per node: 2 makes the tree 8-wide, halving the chain of dependent
/// node loads (each a cache or TLB miss on a large mesh) that bounds incoherent traversal.
const GROUPS: usize = 2;
/// Children per node.
const WIDTH: usize = 4 * GROUPS;

/// A child slot of a node: a leaf range, an inner node, or empty.
const EMPTY: u32 = u32::MAX;
/// Marks a child slot as a leaf: the low bits are the first primitive, the count is beside.
const LEAF_BIT: u32 = 1 << 31;

/// A wide node: the boxes of up to `WIDTH` children in structure-of-arrays form, four lanes
/// per vector, and for each child either an inner-node index or a leaf range.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(crate) struct Node {
    min_x: [Vec4; GROUPS],
    min_y: [Vec4; GROUPS],
    min_z: [Vec4; GROUPS],
    max_x: [Vec4; GROUPS],
    max_y: [Vec4; GROUPS],
    max_z: [Vec4; GROUPS],
    /// Inner child: node index; leaf child: `LEAF_BIT | first`; empty: `EMPTY`.
    child: [u32; WIDTH],
    /// Primitive count of a leaf child.
    count: [u32; WIDTH],
}

/// A BVH over boxes: wide nodes and the primitive order their leaf ranges index.
#[derive(Clone, Debug, Default)]
pub(crate) struct Bvh {
    nodes: Vec<Node>,
    /// `order[k]` is the original index of the k-th primitive of the leaf layout.
    pub order: Vec<u32>,
    /// Bounds of everything (None: empty).
    pub bounds: Option<Aabb>,
    /// A tree of one leaf (fewer primitives than one node's children need no node).
    root_leaf: Option<(u32, u32)>,
}

/// A ray prepared for box tests: origin and reciprocal direction, each component broadcast.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BoxRay {
    o: [Vec4; 3],
    inv_d: [Vec4; 3],
    /// Whether each direction component is negative: the near plane is the max side.
    neg: [bool; 3],
}

impl BoxRay {
    #[inline]
    pub(crate) fn new(o: Vec3, d: Vec3) -> Self {
        let inv = Vec3::ONE / d;
        Self {
            o: [Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z)],
            inv_d: [Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z)],
            neg: [inv.x < 0.0, inv.y < 0.0, inv.z < 0.0],
        }
    }
}

/// Traversal stack entries kept on the stack.
const STACK: usize = 64;

/// Slabs' far ends are stretched by this factor so that rounding in the box test never culls
/// a box whose content the ray does cross (pbrt-v4's 1 + 2γ₃).
const FAR_STRETCH: f32 = 1.0 + 2.0 * gamma(3);

impl Bvh {
    /// Builds the hierarchy over `boxes` (finite, min ≤ max), with at most `max_leaf`
    /// primitives per leaf.
    pub(crate) fn build(boxes: &[Aabb], max_leaf: usize) -> Self {
        if boxes.is_empty() {
            return Self::default();
        }
        let mut prims: Vec<BuildPrim> = boxes
            .iter()
            .enumerate()
            .map(|(i, b)| BuildPrim { min: b.min, max: b.max, index: i as u32 })
            .collect();
        let root = build_node(&mut prims, 0, max_leaf.max(1));
        let order = prims.iter().map(|p| p.index).collect();
        let (min, max) = root.bounds();
        let mut bvh = Self { nodes: Vec::new(), order, bounds: Some(Aabb::new(min, max)), root_leaf: None };
        match &root {
            BuildNode::Leaf { first, count, .. } => bvh.root_leaf = Some((*first, *count)),
            BuildNode::Inner { .. } => {
                bvh.nodes.push(empty_node());
                bvh.collapse(&root, 0);
                // Incoherent rays read the nodes in random order: huge pages spare a page walk
                // per node visit (`memory`).
                bvh.nodes = crate::memory::huge_page_copy(&bvh.nodes);
            }
        }
        bvh
    }

    /// Fills node `slot` with up to `WIDTH` descendants of the binary node `inner`.
    fn collapse(&mut self, inner: &BuildNode, slot: usize) {
        let BuildNode::Inner { children, .. } = inner else { unreachable!("collapse of a leaf") };
        // Open the two children's inner nodes, largest area first, until all slots are used.
        let mut kids: Vec<&BuildNode> = vec![&children[0], &children[1]];
        while kids.len() < WIDTH {
            let best = kids
                .iter()
                .enumerate()
                .filter(|(_, k)| matches!(k, BuildNode::Inner { .. }))
                .max_by(|a, b| {
                    let (a0, a1) = a.1.bounds();
                    let (b0, b1) = b.1.bounds();
                    half_area(a0, a1).total_cmp(&half_area(b0, b1))
                })
                .map(|(i, _)| i);
            let Some(i) = best else { break };
            let BuildNode::Inner { children: c, .. } = kids[i] else { unreachable!() };
            kids[i] = &c[0];
            kids.insert(i + 1, &c[1]);
        }
        let mut node = empty_node();
        let mut pending = Vec::new();
        for (k, kid) in kids.iter().enumerate() {
            let (lo, hi) = kid.bounds();
            let (g, l) = (k / 4, k % 4);
            node.min_x[g][l] = lo.x;
            node.min_y[g][l] = lo.y;
            node.min_z[g][l] = lo.z;
            node.max_x[g][l] = hi.x;
            node.max_y[g][l] = hi.y;
            node.max_z[g][l] = hi.z;
            match kid {
                BuildNode::Leaf { first, count, .. } => {
                    node.child[k] = LEAF_BIT | first;
                    node.count[k] = *count;
                }
                BuildNode::Inner { .. } => {
                    let index = self.nodes.len();
                    self.nodes.push(empty_node());
                    node.child[k] = index as u32;
                    pending.push((*kid, index));
                }
            }
        }
        self.nodes[slot] = node;
        for (kid, index) in pending {
            self.collapse(kid, index);
        }
    }

    /// Memory of the nodes and the primitive order, in bytes.
    pub(crate) fn bytes(&self) -> usize {
        self.nodes.len() * size_of::<Node>() + self.order.len() * size_of::<u32>()
    }

    /// The hierarchy's only leaf (first, count), when it is a single leaf.
    #[inline]
    pub(crate) fn root_leaf(&self) -> Option<(usize, usize)> {
        self.root_leaf.map(|(first, count)| (first as usize, count as usize))
    }

    /// Closest-hit traversal over `[t_min, *t_max]`: calls `leaf(first, count, t_max)` for every
    /// leaf whose box the ray may cross, nearest boxes first; the callback lowers `t_max` when it
    /// finds a hit, which culls the boxes beyond.
    #[inline]
    pub(crate) fn traverse(
        &self,
        ray: &BoxRay,
        t_min: f32,
        t_max: &mut f32,
        leaf: impl FnMut(usize, usize, &mut f32),
    ) {
        self.traverse_prefetching(ray, t_min, t_max, |_, _| {}, leaf)
    }

    /// [`traverse`](Self::traverse), calling `prefetch(first, count)` for every leaf the ray
    /// will visit as soon as it is found, before the nearer ones are intersected, so that the
    /// caller can start loading the leaf's primitives.
    #[inline]
    pub(crate) fn traverse_prefetching(
        &self,
        ray: &BoxRay,
        t_min: f32,
        t_max: &mut f32,
        prefetch: impl Fn(usize, usize),
        mut leaf: impl FnMut(usize, usize, &mut f32),
    ) {
        if let Some((first, count)) = self.root_leaf {
            leaf(first as usize, count as usize, t_max);
            return;
        }
        if self.nodes.is_empty() {
            return;
        }
        // Entries: (child word, count, entry distance). A short array on the stack (it is
        // zeroed per ray, so its size costs), spilling to the heap for pathologically deep trees.
        let mut stack: [(u32, u32, f32); STACK] = [(0, 0, 0.0); STACK];
        let mut spill: Vec<(u32, u32, f32)> = Vec::new();
        let mut sp = 0usize;
        let mut current = 0u32;
        let (nx, ny, nz) = (ray.neg[0], ray.neg[1], ray.neg[2]);
        loop {
            let node = &self.nodes[current as usize];
            // Four slab tests at once per group; the near plane is chosen by the direction's
            // sign.
            let mut hit = 0u32;
            let mut near = [Vec4::ZERO; GROUPS];
            #[allow(clippy::needless_range_loop)] // g indexes six arrays and a bit offset
            for g in 0..GROUPS {
                let (lo_x, hi_x) =
                    if nx { (node.max_x[g], node.min_x[g]) } else { (node.min_x[g], node.max_x[g]) };
                let (lo_y, hi_y) =
                    if ny { (node.max_y[g], node.min_y[g]) } else { (node.min_y[g], node.max_y[g]) };
                let (lo_z, hi_z) =
                    if nz { (node.max_z[g], node.min_z[g]) } else { (node.min_z[g], node.max_z[g]) };
                let tn_x = (lo_x - ray.o[0]) * ray.inv_d[0];
                let tn_y = (lo_y - ray.o[1]) * ray.inv_d[1];
                let tn_z = (lo_z - ray.o[2]) * ray.inv_d[2];
                let tf_x = (hi_x - ray.o[0]) * ray.inv_d[0];
                let tf_y = (hi_y - ray.o[1]) * ray.inv_d[1];
                let tf_z = (hi_z - ray.o[2]) * ray.inv_d[2];
                // NaN (0·∞ for an origin on a slab plane of an axis-parallel ray) must not
                // cull: SSE's `a.max(b)` returns `b` when `a` is NaN, so each slab goes first
                // and the running bound second.
                near[g] = tn_x.max(tn_y.max(tn_z.max(Vec4::splat(t_min))));
                let far = (tf_x * FAR_STRETCH)
                    .min((tf_y * FAR_STRETCH).min((tf_z * FAR_STRETCH).min(Vec4::splat(*t_max))));
                hit |= near[g].cmple(far).bitmask() << (4 * g);
            }
            // Push the hit children, farthest first, so the nearest is popped next.
            let mut order = [(0u32, 0u32, 0.0f32); WIDTH];
            let mut n = 0;
            while hit != 0 {
                let k = hit.trailing_zeros() as usize;
                hit &= hit - 1;
                if node.child[k] != EMPTY {
                    // Start loading what every child the ray crosses holds: a node visit is a
                    // cache miss on a large mesh, and the siblings' misses then overlap instead
                    // of following one another.
                    if node.child[k] & LEAF_BIT == 0 {
                        crate::memory::prefetch_all(&self.nodes[node.child[k] as usize]);
                    } else {
                        prefetch((node.child[k] & !LEAF_BIT) as usize, node.count[k] as usize);
                    }
                    let entry = (node.child[k], node.count[k], near[k / 4][k % 4]);
                    // Insertion sort by distance, descending.
                    let mut j = n;
                    while j > 0 && order[j - 1].2 < entry.2 {
                        order[j] = order[j - 1];
                        j -= 1;
                    }
                    order[j] = entry;
                    n += 1;
                }
            }
            if sp + n > STACK {
                spill.extend_from_slice(&stack[..sp]);
                sp = 0;
            }
            stack[sp..sp + n].copy_from_slice(&order[..n]);
            sp += n;
            // Pop: leaves are intersected at once, the first inner node is visited next.
            loop {
                if sp == 0 {
                    let Some(e) = spill.pop() else { return };
                    stack[0] = e;
                    sp = 1;
                }
                sp -= 1;
                let (word, count, dist) = stack[sp];
                if dist > *t_max {
                    continue;
                }
                if word & LEAF_BIT != 0 {
                    leaf((word & !LEAF_BIT) as usize, count as usize, t_max);
                } else {
                    current = word;
                    break;
                }
            }
        }
    }
}

fn empty_node() -> Node {
    // Empty slots get inverted boxes, which no ray crosses (and `child` says so anyway).
    let inf = [Vec4::splat(f32::INFINITY); GROUPS];
    let neg = [Vec4::splat(f32::NEG_INFINITY); GROUPS];
    Node {
        min_x: inf,
        min_y: inf,
        min_z: inf,
        max_x: neg,
        max_y: neg,
        max_z: neg,
        child: [EMPTY; WIDTH],
        count: [0; WIDTH],
    }
}

/// Builds the binary subtree over `prims`, whose first element is primitive `base` of the
/// final order.
fn build_node(prims: &mut [BuildPrim], base: usize, max_leaf: usize) -> BuildNode {
    let (mut min, mut max) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    let (mut cmin, mut cmax) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
    for p in prims.iter() {
        min = min.min(p.min);
        max = max.max(p.max);
        let c = p.centroid();
        cmin = cmin.min(c);
        cmax = cmax.max(c);
    }
    let n = prims.len();
    let leaf = BuildNode::Leaf { min, max, first: base as u32, count: n as u32 };
    if n == 1 {
        return leaf;
    }

    // Binned SAH over all three axes.
    let extent = cmax - cmin;
    let mut best: Option<(f32, usize, usize)> = None; // (cost, axis, split bin)
    for axis in 0..3 {
        if extent[axis].is_nan() || extent[axis] <= 0.0 {
            continue;
        }
        let scale = BINS as f32 / extent[axis];
        let mut counts = [0u32; BINS];
        let mut bmin = [Vec3::INFINITY; BINS];
        let mut bmax = [Vec3::NEG_INFINITY; BINS];
        for p in prims.iter() {
            let b = (((p.centroid()[axis] - cmin[axis]) * scale) as usize).min(BINS - 1);
            counts[b] += 1;
            bmin[b] = bmin[b].min(p.min);
            bmax[b] = bmax[b].max(p.max);
        }
        // Areas and counts left of each split, then sweep from the right.
        let mut left_area = [0.0f32; BINS];
        let mut left_count = [0u32; BINS];
        let (mut lo, mut hi, mut c) = (Vec3::INFINITY, Vec3::NEG_INFINITY, 0);
        for b in 0..BINS - 1 {
            lo = lo.min(bmin[b]);
            hi = hi.max(bmax[b]);
            c += counts[b];
            left_area[b] = half_area(lo, hi);
            left_count[b] = c;
        }
        let (mut lo, mut hi, mut c) = (Vec3::INFINITY, Vec3::NEG_INFINITY, 0);
        for b in (1..BINS).rev() {
            lo = lo.min(bmin[b]);
            hi = hi.max(bmax[b]);
            c += counts[b];
            let split = b - 1; // bins 0..=split go left
            if left_count[split] == 0 || c == 0 {
                continue;
            }
            let cost = left_area[split] * left_count[split] as f32 + half_area(lo, hi) * c as f32;
            if best.is_none_or(|(bc, _, _)| cost < bc) {
                best = Some((cost, axis, split));
            }
        }
    }

    let node_area = half_area(min, max);
    let mid = match best {
        Some((cost, axis, split)) => {
            let split_cost = TRAVERSAL_COST * node_area + cost;
            if n <= max_leaf && split_cost >= n as f32 * node_area {
                return leaf;
            }
            let scale = BINS as f32 / extent[axis];
            let goes_left =
                |p: &BuildPrim| (((p.centroid()[axis] - cmin[axis]) * scale) as usize).min(BINS - 1) <= split;
            partition(prims, goes_left)
        }
        None if n <= max_leaf => return leaf,
        // All centroids coincide: any split is as good as another.
        None => n / 2,
    };
    let (left, right) = prims.split_at_mut(mid);
    let (l, r) = if n > PARALLEL_THRESHOLD {
        rayon::join(|| build_node(left, base, max_leaf), || build_node(right, base + mid, max_leaf))
    } else {
        (build_node(left, base, max_leaf), build_node(right, base + mid, max_leaf))
    };
    BuildNode::Inner { min, max, children: Box::new([l, r]) }
}

/// Moves the elements satisfying `left` to the front; returns how many there are.
fn partition(prims: &mut [BuildPrim], left: impl Fn(&BuildPrim) -> bool) -> usize {
    let mut i = 0;
    let mut j = prims.len();
    while i < j {
        if left(&prims[i]) {
            i += 1;
        } else {
            j -= 1;
            prims.swap(i, j);
        }
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Ray;
    use crate::sampler::Sampler;

    fn random_boxes(n: usize, seed: u64) -> Vec<Aabb> {
        let mut s = Sampler::new(seed, 0, 0);
        (0..n)
            .map(|_| {
                let c = Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 10.0;
                let e = Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 0.3;
                Aabb::new(c - e, c + e)
            })
            .collect()
    }

    #[test]
    fn traversal_visits_every_box_the_ray_crosses() {
        let boxes = random_boxes(3000, 1);
        let bvh = Bvh::build(&boxes, 4);
        let mut order = bvh.order.clone();
        order.sort_unstable();
        assert_eq!(order, (0..3000).collect::<Vec<u32>>(), "the order is a permutation");
        let mut s = Sampler::new(2, 0, 0);
        for _ in 0..500 {
            let o = Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 12.0 - 1.0;
            let d = crate::sampling::sample_uniform_sphere(s.next_2d());
            let ray = Ray::new(o, d);
            let mut visited = Vec::new();
            let mut t_max = f32::INFINITY;
            bvh.traverse(&BoxRay::new(ray.o, ray.d), 0.0, &mut t_max, |first, count, _| {
                visited.extend(bvh.order[first..first + count].iter().copied());
            });
            for (i, b) in boxes.iter().enumerate() {
                if b.intersect(&ray, 0.0, f32::INFINITY).is_some() {
                    assert!(visited.contains(&(i as u32)), "box {i} crossed but not visited");
                }
            }
        }
    }

    #[test]
    fn tiny_trees_and_identical_boxes() {
        let one = Bvh::build(&[Aabb::UNIT], 4);
        let mut n = 0;
        let ray = BoxRay::new(Vec3::new(0.5, 0.5, -1.0), Vec3::Z);
        one.traverse(&ray, 0.0, &mut f32::INFINITY.clone(), |_, c, _| n += c);
        assert_eq!(n, 1);
        let same = vec![Aabb::UNIT; 100];
        let bvh = Bvh::build(&same, 4);
        let mut n = 0;
        bvh.traverse(&ray, 0.0, &mut f32::INFINITY.clone(), |_, c, _| n += c);
        assert_eq!(n, 100);
    }
}

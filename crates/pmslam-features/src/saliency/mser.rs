//! Maximally stable extremal regions (Matas, Chum, Urban and Pajdla, BMVC 2002) of the
//! saliency map: the bright components of `{q >= l}` (the map quantised to [`LEVELS`] levels
//! of its maximum) whose area changes least as the cut `l` moves, each cut at its own level.
//!
//! The component tree is built by union-find over the pixels in decreasing level order (the
//! construction of VLFeat's `vl_mser`); the variation of a region `R(l)` is
//! `(|R(l - Δ)| - |R(l)|) / |R(l)|` and a region is maximally stable when its variation is
//! below its parent's and not above any child's (VLFeat's definition).

use super::plane::Plane;

/// Quantisation levels of the map (level 0, below `max / LEVELS`, is background).
pub(crate) const LEVELS: usize = 256;

const NONE: u32 = u32::MAX;

/// A node of the component tree: the component `R(level)` as it is after all pixels of
/// `level` are added. `alias` nodes are components that merged into another one at the same
/// level (not regions of their own).
#[derive(Debug, Clone, Copy)]
struct Node {
    level: u16,
    area: u32,
    parent: u32,
    seed: u32,
    alias: bool,
}

/// One band of rows: its component tree, built alone.
#[derive(Debug, Clone, Default)]
struct Band {
    order: Vec<u32>,
    start: Vec<u32>,
    parent: Vec<u32>,
    size: Vec<u32>,
    node_of_root: Vec<u32>,
    nodes: Vec<Node>,
    /// Pixels whose own level's component is the node (not counting descendants).
    own: Vec<u32>,
    /// The smallest (whole-map) pixel index among them.
    min_px: Vec<u32>,
    /// Per band pixel: its node (NONE at level 0).
    pixel_node: Vec<u32>,
    /// Per node: its real node (itself unless it is an alias).
    link: Vec<u32>,
    /// Per real node: the smallest pixel of its subtree.
    sub_min: Vec<u32>,
}

/// Scratch of [`stable_regions`].
#[derive(Debug, Clone, Default)]
pub(crate) struct MserScratch {
    pub q: Vec<u16>,
    bands: [Band; 2],
    /// The joined tree (the bands' nodes, the bottom band's after the top's).
    joined: Vec<Node>,
    own: Vec<u32>,
    min_px: Vec<u32>,
    link: Vec<u32>,
    /// Joined nodes whose subtree the seam join changed: (node, band parent, band area).
    dirty: Vec<(u32, u32, u32)>,
    is_dirty: Vec<bool>,
    walked: Vec<bool>,
    /// Nodes the seam join made part of another node of their level.
    seam_alias: Vec<u32>,
    area_acc: Vec<u32>,
    min_acc: Vec<u32>,
    reps: Vec<u32>,
    /// Per joined node: its variation in its band's tree, and the node that reads.
    spec_var: Vec<f32>,
    spec_top: Vec<u32>,
    rank: Vec<u32>,
    /// The joined tree in canonical order (with the duplicate removal only).
    nodes: Vec<Node>,
    sel: SelectScratch,
}

/// Scratch of [`select`].
#[derive(Debug, Clone, Default)]
struct SelectScratch {
    var: Vec<f32>,
    keep: Vec<bool>,
    /// Per half of the nodes: the parents its nodes make unstable.
    unstable: [Vec<bool>; 2],
    /// Per half of the nodes: its candidates of the disjoint pick, sorted.
    cand: [Vec<u128>; 2],
    blocked: Vec<bool>,
    inside: Vec<bool>,
    jump: Vec<u32>,
    /// Per band: what its pick leaves to the joined tree's.
    picks: [BandPicks; 2],
    /// Per region taken in a band: the root of its unchanged subtree.
    root_of: Vec<u32>,
    /// Per unchanged subtree root: its regions are taken.
    virt: Vec<bool>,
}

/// A selected region: a pixel of it and its level; the region is the 8-connected component
/// of `{q >= level}` through `seed`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Region {
    pub seed: u32,
    pub level: u16,
    pub area: u32,
}

/// The tuning of [`stable_regions`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct MserParams {
    /// Δ in levels (>= 1).
    pub delta: u16,
    pub max_variation: f32,
    pub min_diversity: f32,
    /// Keep no region that contains or is contained in a kept one: the most stable first.
    pub disjoint: bool,
    /// Area limits in map pixels.
    pub min_area: u32,
    pub max_area: u32,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let g = parent[parent[i as usize] as usize];
        parent[i as usize] = g;
        i = g;
    }
    i
}

/// The map's level of each pixel of `v` (`floor(v / max * LEVELS)`, clamped) into `q`.
fn quantise(v: &[f32], max: f32, q: &mut [u16]) {
    let k = LEVELS as f32 / max;
    for (q, &v) in q.iter_mut().zip(v) {
        *q = ((v * k) as usize).min(LEVELS - 1) as u16;
    }
}

/// Rows per band below which the map is not split.
const MIN_BAND_ROWS: usize = 16;

/// The maximally stable bright regions of `map` (`max` its maximum, > 0). `s.q` holds the
/// quantised map afterwards. Maps of 32 rows or more are cut into two bands of rows whose
/// trees are built apart (on two rayon tasks when `parallel`) and joined along the seam
/// (Wilkinson et al., "Concurrent computation of attribute filters on shared memory parallel
/// machines", PAMI 2008). Each band's tree is finished on its own task (same-level merges
/// resolved, areas, smallest pixels); the seam join records the nodes whose subtrees it
/// changed and only those are recomputed (the variations are computed on the band trees
/// meanwhile, and kept where the seam changed nothing they read). The selection runs on the
/// joined tree as it is, each band picking the disjoint regions of its unchanged subtrees;
/// the duplicate removal, whose result depends on the visiting order, runs on the tree put
/// in a canonical order. The regions do not depend on the split or the threads.
pub(crate) fn stable_regions(
    map: &Plane,
    max: f32,
    p: &MserParams,
    s: &mut MserScratch,
    parallel: bool,
) -> Vec<Region> {
    let mid = if map.h >= 2 * MIN_BAND_ROWS { map.h / 2 } else { map.h };
    regions_split_at(map, max, p, s, parallel, mid)
}

/// [`stable_regions`] with the bands split at row `mid` (`1..=h`; `h`: one band).
fn regions_split_at(
    map: &Plane,
    max: f32,
    p: &MserParams,
    s: &mut MserScratch,
    parallel: bool,
    mid: usize,
) -> Vec<Region> {
    let (w, h) = (map.w, map.h);
    // Each band quantises its rows and builds its tree.
    s.q.clear();
    s.q.resize(w * h, 0);
    let (qt, qb) = s.q.split_at_mut(mid * w);
    let (vt, vb) = map.data.split_at(mid * w);
    let [top, bottom] = &mut s.bands;
    let par = parallel && mid < h;
    two(
        par,
        || {
            quantise(vt, max, qt);
            build_band(qt, w, 0, mid, top);
        },
        || {
            quantise(vb, max, qb);
            build_band(qb, w, mid, h, bottom);
        },
    );
    assemble(s, par);
    let bands = std::mem::take(&mut s.bands);
    if p.min_diversity > 0.0 {
        join_seam(s, &bands, w, mid, h);
        s.bands = bands;
        // The duplicate removal visits the nodes in an order that can change the result:
        // the canonical one.
        canonical(s, true);
        return select(p, &s.nodes, &[], None, &mut s.sel, parallel);
    }
    // While the seam is joined (serial), another task computes every node's variation in
    // its band's tree: the joined tree's wherever the seam changed none of the nodes the
    // variation reads.
    let m = s.joined.len();
    let (mut spec_var, mut spec_top) =
        (std::mem::take(&mut s.spec_var), std::mem::take(&mut s.spec_top));
    spec_var.clear();
    spec_var.resize(m, f32::INFINITY);
    spec_top.clear();
    spec_top.resize(m, NONE);
    two(
        par,
        || {
            join_seam(s, &bands, w, mid, h);
            joined_areas(s);
        },
        || band_variations(&bands, p.delta, &mut spec_var, &mut spec_top),
    );
    s.bands = bands;
    (s.spec_var, s.spec_top) = (spec_var, spec_top);
    let bands = Bands {
        top: s.bands[0].nodes.len(),
        dirty: &s.is_dirty,
        spec_var: &s.spec_var,
        spec_top: &s.spec_top,
    };
    select(p, &s.joined, &s.link, Some(bands), &mut s.sel, parallel)
}

/// The component tree of rows `y0..y1` alone (`q` their levels; pixel indices of the whole
/// map).
fn build_band(q: &[u16], w: usize, y0: usize, y1: usize, b: &mut Band) {
    let n = w * (y1 - y0);
    let off = y0 * w;
    let h = y1 - y0;
    // Counting sort by level, high to low; pixel index ascending within a level.
    b.start.clear();
    b.start.resize(LEVELS + 1, 0);
    for &l in q {
        b.start[LEVELS - 1 - l as usize + 1] += 1;
    }
    for i in 0..LEVELS {
        b.start[i + 1] += b.start[i];
    }
    b.order.clear();
    b.order.resize(n, 0);
    {
        let mut next = b.start.clone();
        for (i, &l) in q.iter().enumerate() {
            let k = LEVELS - 1 - l as usize;
            b.order[next[k] as usize] = i as u32;
            next[k] += 1;
        }
    }
    // Union-find over a grid with a one-pixel border that is never added, so every pixel
    // has the same eight neighbour offsets.
    let pw = w + 2;
    let np = pw * (h + 2);
    b.parent.clear();
    b.parent.resize(np, NONE);
    b.size.clear();
    b.size.resize(np, 0);
    b.node_of_root.clear();
    b.node_of_root.resize(np, NONE);
    b.pixel_node.clear();
    b.pixel_node.resize(n, NONE);
    b.nodes.clear();
    b.own.clear();
    b.min_px.clear();
    let pwi = pw as isize;
    let offsets = [-pwi - 1, -pwi, -pwi + 1, -1, 1, pwi - 1, pwi, pwi + 1];
    let padded = |local: u32| -> u32 {
        let l = local as usize;
        (l + 2 * (l / w) + pw + 1) as u32
    };
    // Levels LEVELS - 1 down to 1 (level 0 is the background).
    for k in 0..LEVELS - 1 {
        let level = (LEVELS - 1 - k) as u16;
        let (lo, hi) = (b.start[k] as usize, b.start[k + 1] as usize);
        for &local in &b.order[lo..hi] {
            let px = padded(local);
            let pxu = px as usize;
            b.parent[pxu] = px;
            b.size[pxu] = 1;
            // A component first seen at this level gets its node at the end of the level.
            b.node_of_root[pxu] = NONE;
            let mut rp = px;
            for d in offsets {
                let qi = (pxu as isize + d) as usize;
                let pq = b.parent[qi];
                // Not added yet, or a child of this pixel's root (the usual case once paths
                // are compressed).
                if pq == NONE || pq == rp {
                    continue;
                }
                let rq = find(&mut b.parent, qi as u32);
                if rq == rp {
                    continue;
                }
                let na = lift(&mut b.nodes, b.node_of_root[rp as usize], level, rp);
                let nb = lift(&mut b.nodes, b.node_of_root[rq as usize], level, rq);
                // Union by size, ties to the smaller index: deterministic.
                let (sa, sb) = (b.size[rp as usize], b.size[rq as usize]);
                let (root, other, n_root, n_other) = if sa > sb || (sa == sb && rp < rq) {
                    (rp, rq, na, nb)
                } else {
                    (rq, rp, nb, na)
                };
                b.parent[other as usize] = root;
                b.size[root as usize] = sa + sb;
                let merged = match (n_root, n_other) {
                    (NONE, n) | (n, NONE) => n,
                    (n, o) => {
                        b.nodes[o as usize].parent = n;
                        b.nodes[o as usize].alias = true;
                        n
                    }
                };
                b.node_of_root[root as usize] = merged;
                rp = root;
            }
        }
        for &local in &b.order[lo..hi] {
            let r = find(&mut b.parent, padded(local)) as usize;
            let mut node = b.node_of_root[r];
            if node == NONE {
                node = touch(&mut b.nodes, NONE, level, r as u32);
                b.node_of_root[r] = node;
            }
            b.nodes[node as usize].area = b.size[r];
            b.pixel_node[local as usize] = node;
        }
    }
    // Own pixels and their smallest index, per node.
    b.own.resize(b.nodes.len(), 0);
    b.min_px.resize(b.nodes.len(), NONE);
    for (i, &node) in b.pixel_node.iter().enumerate() {
        if node != NONE {
            b.own[node as usize] += 1;
            b.min_px[node as usize] = b.min_px[node as usize].min((off + i) as u32);
        }
    }
    // Same-level merges resolved: a real node's parent is a real node, an alias's link its
    // real node. (An alias owns no pixel: pixels take their root's node at the end of their
    // level, after the level's merges.)
    let real = |nodes: &[Node], mut i: u32| {
        while i != NONE && nodes[i as usize].alias {
            i = nodes[i as usize].parent;
        }
        i
    };
    b.link.clear();
    b.link.extend((0..b.nodes.len() as u32).map(|i| real(&b.nodes, i)));
    for i in 0..b.nodes.len() {
        if !b.nodes[i].alias {
            b.nodes[i].parent = real(&b.nodes, b.nodes[i].parent);
        }
    }
    // The smallest pixel of each real node's subtree (a parent, of a lower level, is made
    // after its children: one pass in node order).
    b.sub_min.clone_from(&b.min_px);
    for i in 0..b.nodes.len() {
        let up = b.nodes[i].parent;
        if !b.nodes[i].alias && up != NONE {
            b.sub_min[up as usize] = b.sub_min[up as usize].min(b.sub_min[i]);
        }
    }
}

/// The representative of node `i` (itself unless it was merged into a node of its level).
fn canon(link: &mut [u32], mut i: u32) -> u32 {
    while link[i as usize] != i {
        let g = link[link[i as usize] as usize];
        link[i as usize] = g;
        i = g;
    }
    i
}

/// The bands' trees as one (`s.joined`, `s.own`, `s.min_px`, `s.link`): the bottom band's
/// nodes follow the top's (each band copied on its own task when `parallel`); a real node's
/// seed is the smallest pixel of its band subtree.
fn assemble(s: &mut MserScratch, parallel: bool) {
    let [top, bottom] = &s.bands;
    let (nt, nb) = (top.nodes.len(), bottom.nodes.len());
    let m = nt + nb;
    let fit = |v: &mut Vec<u32>| {
        v.clear();
        v.resize(m, 0);
    };
    fit(&mut s.own);
    fit(&mut s.min_px);
    fit(&mut s.link);
    let filler = Node { level: 0, area: 0, parent: NONE, seed: NONE, alias: false };
    s.joined.clear();
    s.joined.resize(m, filler);
    let (jt, jb) = s.joined.split_at_mut(nt);
    let (ot, ob) = s.own.split_at_mut(nt);
    let (mt, mb) = s.min_px.split_at_mut(nt);
    let (lt, lb) = s.link.split_at_mut(nt);
    let copy = |b: &Band,
                off: u32,
                nodes: &mut [Node],
                own: &mut [u32],
                min_px: &mut [u32],
                link: &mut [u32]| {
        let shift = |i: u32| if i == NONE { NONE } else { i + off };
        for (k, n) in b.nodes.iter().enumerate() {
            nodes[k] = Node { parent: shift(n.parent), seed: b.sub_min[k], ..*n };
        }
        own.copy_from_slice(&b.own);
        min_px.copy_from_slice(&b.min_px);
        for (l, &bl) in link.iter_mut().zip(&b.link) {
            *l = shift(bl);
        }
    };
    two(parallel, || copy(top, 0, jt, ot, mt, lt), || copy(bottom, nt as u32, jb, ob, mb, lb));
}

/// Joins the two bands' trees at every 8-connected pair across the seam between rows
/// `mid - 1` and `mid` (Wilkinson's merge), recording in `s.dirty` every node whose subtree
/// changed (the nodes on the merged chains and their ancestors) and in `s.seam_alias` the
/// nodes merged into another of their level.
fn join_seam(s: &mut MserScratch, bands: &[Band; 2], w: usize, mid: usize, h: usize) {
    s.dirty.clear();
    s.seam_alias.clear();
    let m = s.joined.len();
    s.is_dirty.clear();
    s.is_dirty.resize(m, false);
    s.walked.clear();
    s.walked.resize(m, false);
    if mid == 0 || mid >= h {
        return;
    }
    let [top, bottom] = bands;
    let nt = top.nodes.len() as u32;
    let (nodes, link) = (&mut s.joined, &mut s.link);
    let (dirty, is_dirty, walked) = (&mut s.dirty, &mut s.is_dirty, &mut s.walked);
    let mut mark = |nodes: &[Node], i: u32| {
        if !is_dirty[i as usize] {
            is_dirty[i as usize] = true;
            let n = &nodes[i as usize];
            dirty.push((i, n.parent, n.area));
        }
    };
    let up_row = &top.pixel_node[(mid - 1) * w..mid * w];
    let down_row = &bottom.pixel_node[..w];
    for (x, &a) in up_row.iter().enumerate() {
        if a == NONE {
            continue;
        }
        for &b in &down_row[x.saturating_sub(1)..=(x + 1).min(w - 1)] {
            if b == NONE {
                continue;
            }
            // Wilkinson's merge: walk the two ancestor chains up, threading each node of
            // one chain in below the first node of the other that is not above its level.
            let (mut x0, mut y0) = (canon(link, a), canon(link, b + nt));
            if nodes[x0 as usize].level < nodes[y0 as usize].level {
                std::mem::swap(&mut x0, &mut y0);
            }
            let (mut xn, mut yn) = (x0, y0);
            while yn != NONE {
                xn = canon(link, xn);
                yn = canon(link, yn);
                if xn == yn {
                    break;
                }
                mark(nodes, xn);
                mark(nodes, yn);
                let pz = nodes[xn as usize].parent;
                let z = if pz == NONE { NONE } else { canon(link, pz) };
                if z != NONE && nodes[z as usize].level >= nodes[yn as usize].level {
                    xn = z;
                    continue;
                }
                if nodes[xn as usize].level == nodes[yn as usize].level {
                    // One component at this level: xn becomes part of yn.
                    link[xn as usize] = yn;
                    nodes[xn as usize].alias = true;
                    s.seam_alias.push(xn);
                } else {
                    nodes[xn as usize].parent = yn;
                }
                xn = yn;
                yn = z;
            }
            // Above the merged chain every ancestor's subtree grew.
            let mut t = canon(link, xn);
            while !walked[t as usize] {
                walked[t as usize] = true;
                mark(nodes, t);
                let pz = nodes[t as usize].parent;
                if pz == NONE {
                    break;
                }
                t = canon(link, pz);
            }
        }
    }
}

/// Every real node's variation in its band's tree (Δ = `delta` levels) into `var`, and the
/// node it reads `R(l - Δ)` from into `top` (joined indices: the bottom band's follow the
/// top's). It is the joined tree's variation when `top` is unchanged by the seam: the
/// changed nodes are closed upwards, so then neither is any node of the walk up to it.
fn band_variations(bands: &[Band; 2], delta: u16, var: &mut [f32], top: &mut [u32]) {
    let mut off = 0;
    for b in bands {
        let nodes = &b.nodes;
        for (k, n) in nodes.iter().enumerate() {
            if n.alias {
                continue;
            }
            let target = i32::from(n.level) - i32::from(delta);
            let mut a = k as u32;
            loop {
                let up = nodes[a as usize].parent;
                if up == NONE || i32::from(nodes[up as usize].level) < target {
                    break;
                }
                a = up;
            }
            let (area, big) = (n.area as f32, nodes[a as usize].area as f32);
            var[off + k] = (big - area) / area;
            top[off + k] = (off + a as usize) as u32;
        }
        off += nodes.len();
    }
}

/// After [`join_seam`]: every seam alias links straight to its real node, and the areas of
/// the changed nodes are those of the joined tree (the others keep their band's areas).
fn joined_areas(s: &mut MserScratch) {
    for k in 0..s.seam_alias.len() {
        let i = s.seam_alias[k];
        let c = canon(&mut s.link, i);
        s.link[i as usize] = c;
    }
    let (nodes, link) = (&mut s.joined, &s.link);
    let rep = |i: u32| if nodes[i as usize].alias { link[i as usize] } else { i };
    // area(X) = sum over X's members M (the band nodes merged into X) of M's band area less
    // the band areas of M's band children that changed, plus the joined areas of X's
    // children that changed (children first: by level, high first).
    // The smallest pixel likewise (without the subtraction: the joined subtree holds the
    // members' band subtrees).
    s.area_acc.clear();
    s.area_acc.resize(nodes.len(), 0);
    s.min_acc.clear();
    s.min_acc.resize(nodes.len(), NONE);
    s.reps.clear();
    for &(i, band_parent, band_area) in &s.dirty {
        let x = rep(i);
        if x == i {
            s.reps.push(x);
        }
        s.min_acc[x as usize] = s.min_acc[x as usize].min(nodes[i as usize].seed);
        s.area_acc[x as usize] = s.area_acc[x as usize].wrapping_add(band_area);
        if band_parent != NONE {
            let p = rep(band_parent);
            s.area_acc[p as usize] = s.area_acc[p as usize].wrapping_sub(band_area);
        }
    }
    s.reps.sort_unstable_by_key(|&x| (LEVELS as u16 - 1 - nodes[x as usize].level, x));
    for &x in &s.reps {
        let (area, seed) = (s.area_acc[x as usize], s.min_acc[x as usize]);
        (nodes[x as usize].area, nodes[x as usize].seed) = (area, seed);
        let pz = nodes[x as usize].parent;
        if pz != NONE {
            let p = if nodes[pz as usize].alias { link[pz as usize] } else { pz };
            s.area_acc[p as usize] = s.area_acc[p as usize].wrapping_add(area);
            s.min_acc[p as usize] = s.min_acc[p as usize].min(seed);
        }
    }
}

/// `s.nodes`: the joined tree's real nodes sorted by level (high first), with areas
/// recomputed and each node's smallest pixel as its seed; with `ordered`, the nodes of one
/// level are also sorted by that pixel: the same tree, in the same order, however it was
/// built. (Only the duplicate removal visits the nodes in an order that can change the
/// result; the variation, the stability and the disjoint selection do not depend on it.)
fn canonical(s: &mut MserScratch, ordered: bool) {
    let m = s.joined.len();
    for i in 0..m {
        if s.joined[i].alias {
            let c = canon(&mut s.link, i as u32) as usize;
            s.own[c] += s.own[i];
            s.min_px[c] = s.min_px[c].min(s.min_px[i]);
        }
    }
    // Real parents; the real nodes by level (counting sort, index order within a level).
    let mut count = [0u32; LEVELS + 1];
    for i in 0..m {
        if !s.joined[i].alias {
            let pz = s.joined[i].parent;
            s.joined[i].parent = if pz == NONE { NONE } else { canon(&mut s.link, pz) };
            count[LEVELS - s.joined[i].level as usize] += 1;
        }
    }
    for l in 0..LEVELS {
        count[l + 1] += count[l];
    }
    let real = count[LEVELS] as usize;
    let mut by_level = vec![0u32; real];
    {
        let mut next = count;
        for i in 0..m {
            if !s.joined[i].alias {
                let k = LEVELS - 1 - s.joined[i].level as usize;
                by_level[next[k] as usize] = i as u32;
                next[k] += 1;
            }
        }
    }
    // Areas and smallest pixels up the tree (children are above their parents' level).
    for &i in &by_level {
        s.joined[i as usize].area = s.own[i as usize];
    }
    for &i in &by_level {
        let i = i as usize;
        let pz = s.joined[i].parent;
        if pz != NONE {
            let (a, mp) = (s.joined[i].area, s.min_px[i]);
            s.joined[pz as usize].area += a;
            s.min_px[pz as usize] = s.min_px[pz as usize].min(mp);
        }
    }
    // Within a level, by smallest pixel (distinct: regions of one level are disjoint).
    if ordered {
        canonical_order(s, &mut by_level);
    }
    s.rank.clear();
    s.rank.resize(m, NONE);
    for (r, &i) in by_level.iter().enumerate() {
        s.rank[i as usize] = r as u32;
    }
    s.nodes.clear();
    s.nodes.extend(by_level.iter().map(|&i| {
        let n = s.joined[i as usize];
        Node {
            level: n.level,
            area: n.area,
            parent: if n.parent == NONE { NONE } else { s.rank[n.parent as usize] },
            seed: s.min_px[i as usize],
            alias: false,
        }
    }));
}

/// Sorts `by_level` (real nodes by level, high first) by level, then smallest pixel.
fn canonical_order(s: &MserScratch, by_level: &mut [u32]) {
    // One sort of packed keys: level (high first), smallest pixel, node.
    let mut keys: Vec<u128> = by_level
        .iter()
        .map(|&i| {
            let n = &s.joined[i as usize];
            (u128::from(LEVELS as u16 - 1 - n.level) << 64)
                | (u128::from(s.min_px[i as usize]) << 32)
                | u128::from(i)
        })
        .collect();
    keys.sort_unstable();
    for (b, k) in by_level.iter_mut().zip(&keys) {
        *b = *k as u32;
    }
}

/// [`touch`], except that a component new at this level (`current` NONE) stays without a
/// node until the level is complete.
fn lift(nodes: &mut Vec<Node>, current: u32, level: u16, seed: u32) -> u32 {
    if current == NONE { NONE } else { touch(nodes, current, level, seed) }
}

/// The node of a component touched at `level`: its current node if that is of this level,
/// else a new node of this level above it (a new root node when `current` is NONE).
fn touch(nodes: &mut Vec<Node>, current: u32, level: u16, seed: u32) -> u32 {
    if current != NONE && nodes[current as usize].level == level {
        return current;
    }
    let m = nodes.len() as u32;
    nodes.push(Node { level, area: 0, parent: NONE, seed, alias: false });
    if current != NONE {
        nodes[current as usize].parent = m;
    }
    m
}

/// The real parent of real node `i`: its parent, or the node its parent was merged into
/// (`link` holds the real node of every alias; the canonical tree has none).
#[inline]
fn real_parent(nodes: &[Node], link: &[u32], i: usize) -> u32 {
    let up = nodes[i].parent;
    if up != NONE && nodes[up as usize].alias { link[up as usize] } else { up }
}

/// Nodes per task below which the variations are computed on the calling thread.
const PAR_MIN_NODES: usize = 4096;

/// The kept regions of a tree (alias nodes skipped; any order of the nodes), by level
/// (high first), then node. The duplicate removal needs children before parents.
fn select(
    p: &MserParams,
    nodes: &[Node],
    link: &[u32],
    bands: Option<Bands<'_>>,
    s: &mut SelectScratch,
    parallel: bool,
) -> Vec<Region> {
    let m = nodes.len();
    // Every pass below is cut into two halves of the nodes, on two rayon tasks when
    // `parallel` (each node's values are its own: the same bits on any split).
    let par = parallel && m >= PAR_MIN_NODES;
    // On the joined tree the halves are the bands.
    let mid = bands.map_or(m / 2, |b| b.top);
    // Variation: R(l - delta) is the highest ancestor whose level is >= l - delta (or the
    // root of the tree when no ancestor reaches that low).
    let var_of = |i: usize| -> f32 {
        if nodes[i].alias {
            return f32::INFINITY;
        }
        let target = i32::from(nodes[i].level) - i32::from(p.delta);
        let mut a = i as u32;
        loop {
            let up = real_parent(nodes, link, a as usize);
            if up == NONE || i32::from(nodes[up as usize].level) < target {
                break;
            }
            a = up;
        }
        let (area, big) = (nodes[i].area as f32, nodes[a as usize].area as f32);
        (big - area) / area
    };
    // The band trees' variation where the seam changed nothing it reads.
    let var_at = |i: usize| -> f32 {
        if let Some(b) = bands {
            let t = b.spec_top[i];
            if t != NONE && !b.dirty[t as usize] {
                return b.spec_var[i];
            }
        }
        var_of(i)
    };
    // A region is stable when its variation is below its parent's and not above any child's:
    // each half computes its nodes' variations, last node first (a parent usually follows
    // its children in the same half, else its variation is computed again: a function of
    // the tree alone) and marks the parents its nodes make unstable in its own flags.
    s.var.clear();
    s.var.resize(m, f32::INFINITY);
    s.keep.clear();
    s.keep.resize(m, false);
    let [ua, ub] = &mut s.unstable;
    for u in [&mut *ua, &mut *ub] {
        u.clear();
        u.resize(m, false);
    }
    {
        let (ka, kb) = s.keep.split_at_mut(mid);
        let (va, vb) = s.var.split_at_mut(mid);
        let local = |start: usize, ks: &mut [bool], vs: &mut [f32], unstable: &mut [bool]| {
            for k in (0..ks.len()).rev() {
                let i = start + k;
                if nodes[i].alias {
                    ks[k] = false;
                    continue;
                }
                let v = var_at(i);
                vs[k] = v;
                let up = real_parent(nodes, link, i);
                let below = up == NONE || {
                    let u = up as usize;
                    let vu = if u > i && u < start + vs.len() { vs[u - start] } else { var_at(u) };
                    v < vu
                };
                if up != NONE && below {
                    unstable[up as usize] = true;
                }
                ks[k] = below
                    && v <= p.max_variation
                    && nodes[i].area >= p.min_area
                    && nodes[i].area <= p.max_area;
            }
        };
        two(par, || local(0, ka, va, ua), || local(mid, kb, vb, ub));
    }
    let var = &s.var;
    // Kept: stable and in range; with disjoint regions and no duplicate removal, each half
    // also collects and sorts its candidates for the greedy pick.
    let early = p.disjoint && p.min_diversity <= 0.0;
    // With the bands known, each band also runs the disjoint pick on its unchanged nodes
    // (`band_pick`); the changed ones are left to one pick over the joined tree.
    let banded = bands.filter(|_| early);
    for v in [&mut s.blocked, &mut s.inside, &mut s.virt] {
        v.clear();
        v.resize(if banded.is_some() { m } else { 0 }, false);
    }
    s.root_of.clear();
    s.root_of.resize(if banded.is_some() { m } else { 0 }, NONE);
    {
        let (ka, kb) = s.keep.split_at_mut(mid);
        let [ca, cb] = &mut s.cand;
        let [pa, pb] = &mut s.picks;
        let (ua, ub) = (&s.unstable[0], &s.unstable[1]);
        let cut = if banded.is_some() { mid } else { 0 };
        let (bla, blb) = s.blocked.split_at_mut(cut);
        let (ina, inb) = s.inside.split_at_mut(cut);
        let (ra, rb) = s.root_of.split_at_mut(cut);
        let finish = |start: usize,
                      ks: &mut [bool],
                      cand: &mut Vec<u128>,
                      picks: &mut BandPicks,
                      band: BandArrays<'_>| {
            cand.clear();
            for (k, kp) in ks.iter_mut().enumerate() {
                let i = start + k;
                *kp = *kp && !ua[i] && !ub[i];
                if early && *kp {
                    cand.push(candidate_key(nodes, var, i));
                }
            }
            cand.sort_unstable();
            if let Some(b) = banded {
                ks.fill(false);
                band_pick(nodes, link, b.dirty, start, cand, ks, band, picks);
            }
        };
        two(
            par,
            || finish(0, ka, ca, pa, BandArrays { blocked: bla, inside: ina, root_of: ra }),
            || finish(mid, kb, cb, pb, BandArrays { blocked: blb, inside: inb, root_of: rb }),
        );
    }
    // Duplicates: a kept region whose nearest kept ancestor is barely larger; the one with
    // the larger variation goes (children come before parents in `nodes`). None when
    // min_diversity is 0.
    // jump[i]: an ancestor of i with no kept node strictly between (nodes only ever leave
    // the kept set, so the shortcuts stay valid).
    if p.min_diversity > 0.0 {
        s.jump.clear();
        s.jump.extend((0..m).map(|i| real_parent(nodes, link, i)));
        for i in 0..m {
            while s.keep[i] {
                let a = nearest_kept(&mut s.jump, &s.keep, i);
                if a == NONE {
                    break;
                }
                let (ai, aa) = (nodes[i].area as f32, nodes[a as usize].area as f32);
                if (aa - ai) / aa >= p.min_diversity {
                    break;
                }
                if s.var[i] <= s.var[a as usize] {
                    s.keep[a as usize] = false;
                } else {
                    s.keep[i] = false;
                }
            }
        }
    }
    if p.disjoint {
        if !early {
            let cand = &mut s.cand[0];
            cand.clear();
            cand.extend((0..m).filter(|&i| s.keep[i]).map(|i| candidate_key(nodes, var, i)));
            cand.sort_unstable();
            s.cand[1].clear();
        }
        if banded.is_some() {
            joined_pick(nodes, link, s);
        } else {
            let [ca, cb] = &s.cand;
            disjoint(nodes, link, ca, cb, &mut s.keep, &mut s.blocked, &mut s.inside);
        }
    }
    // By level (high first), then node: a band's nodes are made level by level from the
    // top (and the canonical tree is sorted), so the kept nodes of each band are in that
    // order already; the two lists are merged.
    let split = bands.map_or(m, |b| b.top);
    let region = |i: usize| {
        let n = &nodes[i];
        Region { seed: n.seed, level: n.level, area: n.area }
    };
    let mut top = (0..split).filter(|&i| s.keep[i]).peekable();
    let mut bottom = (split..m).filter(|&i| s.keep[i]).peekable();
    let mut out = Vec::new();
    loop {
        let next = match (top.peek(), bottom.peek()) {
            (Some(&a), Some(&b)) => {
                if nodes[b].level > nodes[a].level {
                    bottom.next()
                } else {
                    top.next()
                }
            }
            (Some(_), None) => top.next(),
            (None, Some(_)) => bottom.next(),
            (None, None) => break,
        };
        out.extend(next.map(region));
    }
    out
}

/// The bands of a joined tree: the top band's nodes come first; `dirty[i]`: the seam join
/// changed node `i`'s subtree (every ancestor of such a node is one too).
#[derive(Debug, Clone, Copy)]
struct Bands<'a> {
    top: usize,
    dirty: &'a [bool],
    /// The variations of [`band_variations`] and the nodes they read.
    spec_var: &'a [f32],
    spec_top: &'a [u32],
}

/// One band's part of the pick's arrays (indexed from the band's first node).
struct BandArrays<'a> {
    blocked: &'a mut [bool],
    inside: &'a mut [bool],
    root_of: &'a mut [u32],
}

/// What a band's pick leaves to the pick over the joined tree.
#[derive(Debug, Clone, Default)]
struct BandPicks {
    /// Candidates on changed nodes, in pick order.
    dirty: Vec<u128>,
    /// Per unchanged subtree (its root's parent changed, or it has none) in which a
    /// region was taken: the key of the first one taken (the most stable), and the root.
    first: Vec<(u128, u32)>,
    /// The regions taken, in order.
    taken: Vec<u32>,
}

/// The greedy disjoint pick of [`disjoint`] on one band's unchanged nodes (`start..` the
/// band's nodes, `cand` its candidates in pick order; `keep` cleared), each unchanged subtree
/// alone: no ancestor of an unchanged node is changed inside the subtree, so its pick is the
/// one of the whole tree restricted to it, unless a changed ancestor is taken first. Whether
/// it is, [`joined_pick`] decides with each subtree standing for its first region: a region
/// taken in a subtree blocks the ancestors outside it exactly when the first one does (it
/// comes first), and a taken ancestor rejects the subtree's regions that come after it, which
/// are all of them when it comes before the first.
#[allow(clippy::too_many_arguments, reason = "one private helper of `select`")]
fn band_pick(
    nodes: &[Node],
    link: &[u32],
    dirty: &[bool],
    start: usize,
    cand: &[u128],
    keep: &mut [bool],
    a: BandArrays<'_>,
    picks: &mut BandPicks,
) {
    picks.dirty.clear();
    picks.first.clear();
    picks.taken.clear();
    let BandArrays { blocked, inside, root_of } = a;
    // An unchanged node's parent is in its band; NONE stands for "outside the subtree".
    let up = |i: u32| {
        let a = real_parent(nodes, link, i as usize);
        if a == NONE || dirty[a as usize] { NONE } else { a }
    };
    let at = |i: u32| i as usize - start;
    for &key in cand {
        let i = key as u32;
        if dirty[i as usize] {
            picks.dirty.push(key);
            continue;
        }
        if blocked[at(i)] {
            continue;
        }
        let mut a = up(i);
        while a != NONE && !blocked[at(a)] && !inside[at(a)] {
            a = up(a);
        }
        if a != NONE && (keep[at(a)] || inside[at(a)]) {
            let mut b = i;
            while b != a && !inside[at(b)] {
                inside[at(b)] = true;
                b = up(b);
            }
            continue;
        }
        keep[at(i)] = true;
        picks.taken.push(i);
        // Block the ancestors; the first region taken in a subtree reaches its root.
        let (mut a, mut last) = (i, i);
        while a != NONE && !blocked[at(a)] {
            blocked[at(a)] = true;
            last = a;
            a = up(a);
        }
        let root = if a == NONE {
            picks.first.push((key, last));
            last
        } else {
            root_of[at(a)]
        };
        let mut b = i;
        while b != a {
            root_of[at(b)] = root;
            b = up(b);
        }
    }
}

/// The disjoint pick over the changed nodes, each unchanged subtree standing for its first
/// region (see [`band_pick`]); then the regions of the subtrees whose first region is taken.
fn joined_pick(nodes: &[Node], link: &[u32], s: &mut SelectScratch) {
    let [pa, pb] = &s.picks;
    // (key, node, whether the node is an unchanged subtree's root standing for it)
    let mut order: Vec<(u128, u32, bool)> = Vec::new();
    for picks in [pa, pb] {
        order.extend(picks.dirty.iter().map(|&k| (k, k as u32, false)));
        for &(key, root) in &picks.first {
            if real_parent(nodes, link, root as usize) == NONE {
                // A whole tree of one band: nothing outside it.
                s.virt[root as usize] = true;
            } else {
                order.push((key, root, true));
            }
        }
    }
    order.sort_unstable_by_key(|e| e.0);
    let (keep, blocked, inside) = (&mut s.keep, &mut s.blocked, &mut s.inside);
    let up = |i: u32| real_parent(nodes, link, i as usize);
    for (_, v, subtree) in order {
        // A subtree stands as a leaf below its root's parent: never blocked, and its walks
        // start at that parent.
        if !subtree && blocked[v as usize] {
            continue;
        }
        let from = if subtree { up(v) } else { v };
        let mut a = up(v);
        while a != NONE && !blocked[a as usize] && !inside[a as usize] {
            a = up(a);
        }
        if a != NONE && (keep[a as usize] || inside[a as usize]) {
            let mut b = from;
            while b != a && !inside[b as usize] {
                inside[b as usize] = true;
                b = up(b);
            }
            continue;
        }
        if subtree {
            s.virt[v as usize] = true;
        } else {
            keep[v as usize] = true;
        }
        let mut a = from;
        while a != NONE && !blocked[a as usize] {
            blocked[a as usize] = true;
            a = up(a);
        }
    }
    for picks in [pa, pb] {
        for &i in &picks.taken {
            if !s.virt[s.root_of[i as usize] as usize] {
                keep[i as usize] = false;
            }
        }
    }
}

/// `a()` and `b()`, on two rayon tasks when `par`.
fn two(par: bool, a: impl FnOnce() + Send, b: impl FnOnce() + Send) {
    if par {
        rayon::join(a, b);
    } else {
        a();
        b();
    }
}

/// The greedy pick's order of node `i`: variation (non-negative: its bits order like the
/// values), then level (high first), then node, packed in one key.
fn candidate_key(nodes: &[Node], var: &[f32], i: usize) -> u128 {
    (u128::from(var[i].to_bits()) << 64)
        | (u128::from(LEVELS as u16 - 1 - nodes[i].level) << 32)
        | i as u128
}

/// Of nested kept regions, only the most stable (smallest variation; ties: the higher level,
/// then the earlier node) and the regions disjoint from it stay.
/// The nearest kept strict ancestor of `i` (NONE if none), following and shortening `jump`.
fn nearest_kept(jump: &mut [u32], keep: &[bool], i: usize) -> u32 {
    let mut a = jump[i];
    while a != NONE && !keep[a as usize] {
        let next = jump[a as usize];
        jump[i] = next;
        a = next;
    }
    a
}

fn disjoint(
    nodes: &[Node],
    link: &[u32],
    cand_a: &[u128],
    cand_b: &[u128],
    keep: &mut [bool],
    blocked: &mut Vec<bool>,
    inside: &mut Vec<bool>,
) {
    // The candidates (`candidate_key`) in order: the merge of two sorted lists of distinct
    // keys, the order of one sort of both.
    let (mut ia, mut ib) = (0, 0);
    let merged = std::iter::from_fn(|| {
        let next = match (cand_a.get(ia), cand_b.get(ib)) {
            (Some(&a), Some(&b)) if a < b => {
                ia += 1;
                a
            }
            (_, Some(&b)) => {
                ib += 1;
                b
            }
            (Some(&a), None) => {
                ia += 1;
                a
            }
            (None, None) => return None,
        };
        Some(next)
    });
    keep.fill(false);
    // blocked[i]: i is an accepted region or one of its ancestors (an upward-closed set);
    // inside[i]: i is known to lie inside an accepted region.
    blocked.clear();
    blocked.resize(nodes.len(), false);
    inside.clear();
    inside.resize(nodes.len(), false);
    for key in merged {
        let i = key as u32 as usize;
        if blocked[i] {
            continue;
        }
        // The first blocked ancestor: if it is not accepted itself, it holds an accepted
        // region in another branch, so none of its ancestors is accepted (they are disjoint).
        let mut a = real_parent(nodes, link, i);
        while a != NONE && !blocked[a as usize] && !inside[a as usize] {
            a = real_parent(nodes, link, a as usize);
        }
        if a != NONE && (keep[a as usize] || inside[a as usize]) {
            // Inside an accepted region: so is the path up to it.
            let mut b = i as u32;
            while b != a && !inside[b as usize] {
                inside[b as usize] = true;
                b = real_parent(nodes, link, b as usize);
            }
            continue;
        }
        keep[i] = true;
        let mut a = i as u32;
        while a != NONE && !blocked[a as usize] {
            blocked[a as usize] = true;
            a = real_parent(nodes, link, a as usize);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: for every level, the components of `{q >= l}` by flood fill; a region is
    /// identified by its pixel set; parents are the components one level down.
    fn brute(q: &[u16], w: usize, h: usize, p: &MserParams) -> Vec<(u16, Vec<usize>, f32)> {
        // Components at each level: (level, sorted pixels).
        let comps = |l: u16| -> Vec<Vec<usize>> {
            let mut seen = vec![false; w * h];
            let mut out = Vec::new();
            for s in 0..w * h {
                if seen[s] || q[s] < l {
                    continue;
                }
                let (mut stack, mut px) = (vec![s], Vec::new());
                seen[s] = true;
                while let Some(c) = stack.pop() {
                    px.push(c);
                    let (x, y) = (c % w, c / w);
                    for yy in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                        for xx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                            let d = yy * w + xx;
                            if !seen[d] && q[d] >= l {
                                seen[d] = true;
                                stack.push(d);
                            }
                        }
                    }
                }
                px.sort_unstable();
                out.push(px);
            }
            out
        };
        // Distinct regions: a component at level l that is not the same set at level l + 1.
        let mut regions: Vec<(u16, Vec<usize>)> = Vec::new();
        for l in (1..LEVELS as u16).rev() {
            let above = if (l as usize) < LEVELS - 1 { comps(l + 1) } else { Vec::new() };
            for c in comps(l) {
                if !above.contains(&c) {
                    regions.push((l, c));
                }
            }
        }
        let containing = |l: i32, px: usize| -> Vec<usize> {
            let l = l.max(1) as u16;
            comps(l).into_iter().find(|c| c.contains(&px)).unwrap_or_default()
        };
        let var = |(l, c): &(u16, Vec<usize>)| -> f32 {
            let big = containing(i32::from(*l) - i32::from(p.delta), c[0]);
            (big.len() as f32 - c.len() as f32) / c.len() as f32
        };
        // Parent of a region: the smallest distinct region strictly containing it.
        let parent = |r: &(u16, Vec<usize>)| -> Option<&(u16, Vec<usize>)> {
            regions
                .iter()
                .filter(|o| o.0 < r.0 && o.1.len() >= r.1.len() && o.1.contains(&r.1[0]))
                .max_by_key(|o| o.0)
        };
        let mut kept: Vec<&(u16, Vec<usize>)> = regions
            .iter()
            .filter(|r| {
                let v = var(r);
                let children_ok = regions
                    .iter()
                    .filter(|c| parent(c).is_some_and(|pp| pp == *r))
                    .all(|c| v <= var(c));
                let parent_ok = parent(r).is_none_or(|pp| v < var(pp));
                children_ok
                    && parent_ok
                    && v <= p.max_variation
                    && r.1.len() as u32 >= p.min_area
                    && r.1.len() as u32 <= p.max_area
            })
            .collect();
        kept.sort_by_key(|r| std::cmp::Reverse(r.0));
        kept.into_iter().map(|r| (r.0, r.1.clone(), var(r))).collect()
    }

    fn pixels_of(q: &[u16], w: usize, h: usize, r: &Region) -> Vec<usize> {
        let mut seen = vec![false; w * h];
        let (mut stack, mut px) = (vec![r.seed as usize], Vec::new());
        seen[r.seed as usize] = true;
        while let Some(c) = stack.pop() {
            px.push(c);
            let (x, y) = (c % w, c / w);
            for yy in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                for xx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                    let d = yy * w + xx;
                    if !seen[d] && q[d] >= r.level {
                        seen[d] = true;
                        stack.push(d);
                    }
                }
            }
        }
        px.sort_unstable();
        px
    }

    #[test]
    fn the_tree_gives_the_regions_of_a_brute_force_search() {
        // Smooth bumps plus a pseudo-random ripple on a 24 x 20 map, few levels used.
        let (w, h) = (24, 20);
        for seed in 0..4u32 {
            let map = Plane::from_fn(w, h, |x, y| {
                let (xf, yf) = (x as f32, y as f32);
                let bump = |cx: f32, cy: f32, s: f32| {
                    (-((xf - cx).powi(2) + (yf - cy).powi(2)) / (2.0 * s * s)).exp()
                };
                let r = ((x as u32 * 73 + y as u32 * 151 + seed * 37) % 23) as f32 / 23.0;
                bump(6.0, 6.0, 2.5) + 0.7 * bump(17.0, 12.0, 3.5) + 0.1 * r
            });
            let max = map.max();
            for (delta, div) in [(5u16, 0.0f32), (20, 0.0), (12, 0.3)] {
                let p = MserParams {
                    delta,
                    max_variation: 10.0,
                    min_diversity: div,
                    disjoint: false,
                    min_area: 2,
                    max_area: 400,
                };
                let mut s = MserScratch::default();
                let fast = stable_regions(&map, max, &p, &mut s, false);
                let q = s.q.clone();
                // Two bands joined along any seam, built on one or two threads: the same
                // regions as one band.
                let sorted = |mut r: Vec<Region>| {
                    r.sort_by_key(|r| (r.level, r.seed));
                    r
                };
                for mid in [1, 7, 10, 19] {
                    for par in [false, true] {
                        let split = regions_split_at(&map, max, &p, &mut s, par, mid);
                        assert_eq!(sorted(split), sorted(fast.clone()), "seed {seed}, seam {mid}");
                    }
                }
                let mut got: Vec<(u16, Vec<usize>)> =
                    fast.iter().map(|r| (r.level, pixels_of(&q, w, h, r))).collect();
                for (r, g) in fast.iter().zip(&got) {
                    assert_eq!(r.area as usize, g.1.len());
                }
                if div == 0.0 {
                    let want = brute(&q, w, h, &p);
                    // Disjoint: greedily the smallest variation (then the higher level) that
                    // shares no pixel with a region already taken.
                    let mut order = want.clone();
                    order.sort_by(|a, b| a.2.total_cmp(&b.2).then(b.0.cmp(&a.0)));
                    let mut taken: Vec<(u16, Vec<usize>)> = Vec::new();
                    for (l, px, _) in order {
                        if taken.iter().all(|t| !t.1.iter().any(|x| px.contains(x))) {
                            taken.push((l, px));
                        }
                    }
                    let mut want: Vec<(u16, Vec<usize>)> =
                        want.into_iter().map(|(l, px, _)| (l, px)).collect();
                    got.sort();
                    want.sort();
                    assert!(want.len() > 2, "{}", want.len());
                    assert_eq!(got, want, "seed {seed}, delta {delta}");
                    let d = stable_regions(
                        &map,
                        max,
                        &MserParams { disjoint: true, ..p },
                        &mut s,
                        true,
                    );
                    let mut got_d: Vec<(u16, Vec<usize>)> =
                        d.iter().map(|r| (r.level, pixels_of(&s.q, w, h, r))).collect();
                    got_d.sort();
                    taken.sort();
                    assert!(taken.len() < want.len(), "nested regions exist");
                    assert_eq!(got_d, taken, "disjoint: seed {seed}, delta {delta}");
                    // The same pick with the bands split anywhere (each band's unchanged
                    // subtrees picked on their own).
                    for mid in [1, 7, 10, 19] {
                        let pd = MserParams { disjoint: true, ..p };
                        let d = regions_split_at(&map, max, &pd, &mut s, true, mid);
                        let mut split_d: Vec<(u16, Vec<usize>)> =
                            d.iter().map(|r| (r.level, pixels_of(&s.q, w, h, r))).collect();
                        split_d.sort();
                        assert_eq!(split_d, taken, "disjoint: seed {seed}, seam {mid}");
                    }
                } else {
                    // Diversity only removes regions, and no kept region nests in another
                    // kept one of almost the same area.
                    let all = stable_regions(
                        &map,
                        max,
                        &MserParams { min_diversity: 0.0, ..p },
                        &mut s,
                        false,
                    );
                    assert!(fast.len() <= all.len() && fast.iter().all(|r| all.contains(r)));
                    for a in &got {
                        for b in &got {
                            if a != b && b.1.len() > a.1.len() && b.1.contains(&a.1[0]) {
                                let d = (b.1.len() - a.1.len()) as f32 / b.1.len() as f32;
                                assert!(d >= div, "{d}");
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn joined_bands_give_the_tree_of_one_band_on_textured_maps() {
        // Many components crossing the seam at many levels: a hashed texture, blurred a
        // little so that the components are not all single pixels.
        let (w, h) = (61, 64);
        for seed in 0..3u32 {
            let hash = |x: usize, y: usize| {
                let v = (x as u32).wrapping_mul(2_654_435_761)
                    ^ (y as u32 + seed * 977).wrapping_mul(40_503);
                (v.wrapping_mul(2_246_822_519) >> 16) as f32 / 65_536.0
            };
            let map = Plane::from_fn(w, h, |x, y| {
                let mut acc = 0.0;
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    acc += hash(x + dx, y + dy);
                }
                acc + 0.5 * ((x as f32 * 0.3).sin() * (y as f32 * 0.2).cos())
            });
            let max = map.max();
            for disjoint in [false, true] {
                let p = MserParams {
                    delta: 6,
                    max_variation: 2.0,
                    min_diversity: 0.1,
                    disjoint,
                    min_area: 1,
                    max_area: 4000,
                };
                let mut s = MserScratch::default();
                let one = regions_split_at(&map, max, &p, &mut s, false, h);
                assert!(one.len() > 20, "{}", one.len());
                // Without the duplicate removal the order of a level's nodes is not fixed:
                // compare the sets.
                let p0 = MserParams { min_diversity: 0.0, ..p };
                let mut one0 = regions_split_at(&map, max, &p0, &mut s, false, h);
                one0.sort_by_key(|r| (r.level, r.seed));
                for mid in [1, 2, 31, 32, 63] {
                    let two = regions_split_at(&map, max, &p, &mut s, true, mid);
                    assert_eq!(two, one, "seed {seed}, seam {mid}, disjoint {disjoint}");
                    let mut two0 = regions_split_at(&map, max, &p0, &mut s, true, mid);
                    two0.sort_by_key(|r| (r.level, r.seed));
                    assert_eq!(two0, one0, "seed {seed}, seam {mid}, disjoint {disjoint}");
                }
            }
        }
    }

    #[test]
    fn a_plateau_with_sharp_edges_is_one_stable_region() {
        // A 6 x 6 block of 1 on a ramp below 0.2: the block is stable for every cut in
        // (0.2, 1].
        let map = Plane::from_fn(30, 30, |x, y| {
            if (10..16).contains(&x) && (8..14).contains(&y) { 1.0 } else { 0.2 * x as f32 / 30.0 }
        });
        let p = MserParams {
            delta: 10,
            max_variation: 0.25,
            min_diversity: 0.2,
            disjoint: false,
            min_area: 4,
            max_area: 500,
        };
        let r = stable_regions(&map, 1.0, &p, &mut MserScratch::default(), true);
        assert_eq!(r.len(), 1, "{r:?}");
        assert_eq!(r[0].area, 36);
    }
}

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

/// Scratch of [`stable_regions`].
#[derive(Debug, Clone, Default)]
pub(crate) struct MserScratch {
    pub q: Vec<u16>,
    order: Vec<u32>,
    start: Vec<u32>,
    parent: Vec<u32>,
    size: Vec<u32>,
    node_of_root: Vec<u32>,
    nodes: Vec<Node>,
    var: Vec<f32>,
    child_min: Vec<f32>,
    keep: Vec<bool>,
    blocked: Vec<bool>,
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

/// The map's level of each pixel (`floor(v / max * LEVELS)`, clamped); `q` has the map's size.
pub(crate) fn quantise(map: &Plane, max: f32, q: &mut Vec<u16>) {
    let k = LEVELS as f32 / max;
    q.clear();
    q.extend(map.data.iter().map(|&v| ((v * k) as usize).min(LEVELS - 1) as u16));
}

/// The maximally stable bright regions of `map` (`max` its maximum, > 0), in tree order
/// (children before parents). `s.q` holds the quantised map afterwards.
pub(crate) fn stable_regions(
    map: &Plane,
    max: f32,
    p: &MserParams,
    s: &mut MserScratch,
) -> Vec<Region> {
    let (w, h) = (map.w, map.h);
    let n = w * h;
    quantise(map, max, &mut s.q);
    // Counting sort by level, high to low; pixel index ascending within a level.
    s.start.clear();
    s.start.resize(LEVELS + 1, 0);
    for &l in &s.q {
        s.start[LEVELS - 1 - l as usize + 1] += 1;
    }
    for i in 0..LEVELS {
        s.start[i + 1] += s.start[i];
    }
    s.order.clear();
    s.order.resize(n, 0);
    {
        let mut next = s.start.clone();
        for (i, &l) in s.q.iter().enumerate() {
            let b = LEVELS - 1 - l as usize;
            s.order[next[b] as usize] = i as u32;
            next[b] += 1;
        }
    }
    s.parent.clear();
    s.parent.resize(n, NONE);
    s.size.clear();
    s.size.resize(n, 0);
    s.node_of_root.clear();
    s.node_of_root.resize(n, NONE);
    s.nodes.clear();
    // Levels LEVELS - 1 down to 1 (level 0 is the background).
    for b in 0..LEVELS - 1 {
        let level = (LEVELS - 1 - b) as u16;
        let (lo, hi) = (s.start[b] as usize, s.start[b + 1] as usize);
        for k in lo..hi {
            let px = s.order[k];
            let pxu = px as usize;
            s.parent[pxu] = px;
            s.size[pxu] = 1;
            // A component first seen at this level gets its node at the end of the level.
            s.node_of_root[pxu] = NONE;
            let mut rp = px;
            let (x, y) = (pxu % w, pxu / w);
            let (x0, x1) = (x.saturating_sub(1), (x + 1).min(w - 1));
            for yy in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                for q in yy * w + x0..=yy * w + x1 {
                    if s.parent[q] == NONE {
                        continue;
                    }
                    let rq = find(&mut s.parent, q as u32);
                    if rq == rp {
                        continue;
                    }
                    let na = lift(&mut s.nodes, s.node_of_root[rp as usize], level, rp);
                    let nb = lift(&mut s.nodes, s.node_of_root[rq as usize], level, rq);
                    // Union by size, ties to the smaller index: deterministic.
                    let (sa, sb) = (s.size[rp as usize], s.size[rq as usize]);
                    let (root, other, n_root, n_other) = if sa > sb || (sa == sb && rp < rq) {
                        (rp, rq, na, nb)
                    } else {
                        (rq, rp, nb, na)
                    };
                    s.parent[other as usize] = root;
                    s.size[root as usize] = sa + sb;
                    let merged = match (n_root, n_other) {
                        (NONE, n) | (n, NONE) => n,
                        (n, o) => {
                            s.nodes[o as usize].parent = n;
                            s.nodes[o as usize].alias = true;
                            n
                        }
                    };
                    s.node_of_root[root as usize] = merged;
                    rp = root;
                }
            }
        }
        for k in lo..hi {
            let r = find(&mut s.parent, s.order[k]) as usize;
            let mut node = s.node_of_root[r];
            if node == NONE {
                node = touch(&mut s.nodes, NONE, level, r as u32);
                s.node_of_root[r] = node;
            }
            s.nodes[node as usize].area = s.size[r];
        }
    }
    select(p, s)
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

/// The first real (non-alias) ancestor of node `i`.
fn real_parent(nodes: &[Node], i: usize) -> u32 {
    let mut p = nodes[i].parent;
    while p != NONE && nodes[p as usize].alias {
        p = nodes[p as usize].parent;
    }
    p
}

fn select(p: &MserParams, s: &mut MserScratch) -> Vec<Region> {
    let nodes = &s.nodes;
    let m = nodes.len();
    // Variation: R(l - delta) is the highest ancestor whose level is >= l - delta (or the
    // root of the tree when no ancestor reaches that low).
    s.var.clear();
    s.var.resize(m, f32::INFINITY);
    for i in 0..m {
        if nodes[i].alias {
            continue;
        }
        let target = i32::from(nodes[i].level) - i32::from(p.delta);
        let mut a = i as u32;
        loop {
            let up = real_parent(nodes, a as usize);
            if up == NONE || i32::from(nodes[up as usize].level) < target {
                break;
            }
            a = up;
        }
        let (area, big) = (nodes[i].area as f32, nodes[a as usize].area as f32);
        s.var[i] = (big - area) / area;
    }
    s.child_min.clear();
    s.child_min.resize(m, f32::INFINITY);
    for i in 0..m {
        if nodes[i].alias {
            continue;
        }
        let up = real_parent(nodes, i);
        if up != NONE {
            s.child_min[up as usize] = s.child_min[up as usize].min(s.var[i]);
        }
    }
    s.keep.clear();
    s.keep.resize(m, false);
    for i in 0..m {
        if nodes[i].alias {
            continue;
        }
        let up = real_parent(nodes, i);
        let v = s.var[i];
        let stable = v <= s.child_min[i] && (up == NONE || v < s.var[up as usize]);
        s.keep[i] = stable
            && v <= p.max_variation
            && nodes[i].area >= p.min_area
            && nodes[i].area <= p.max_area;
    }
    // Duplicates: a kept region whose nearest kept ancestor is barely larger; the one with
    // the larger variation goes (children come before parents in `nodes`).
    for i in 0..m {
        while s.keep[i] {
            let mut a = real_parent(nodes, i);
            while a != NONE && !s.keep[a as usize] {
                a = real_parent(nodes, a as usize);
            }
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
    if p.disjoint {
        disjoint(nodes, &s.var, &mut s.keep, &mut s.blocked);
    }
    (0..m)
        .filter(|&i| s.keep[i])
        .map(|i| Region { seed: nodes[i].seed, level: nodes[i].level, area: nodes[i].area })
        .collect()
}

/// Of nested kept regions, only the most stable (smallest variation; ties: the higher level,
/// then the earlier node) and the regions disjoint from it stay.
fn disjoint(nodes: &[Node], var: &[f32], keep: &mut [bool], blocked: &mut Vec<bool>) {
    let mut cand: Vec<usize> = (0..nodes.len()).filter(|&i| keep[i]).collect();
    cand.sort_by(|&a, &b| {
        var[a].total_cmp(&var[b]).then(nodes[b].level.cmp(&nodes[a].level)).then(a.cmp(&b))
    });
    keep.fill(false);
    // blocked[i]: i is an accepted region or one of its ancestors.
    blocked.clear();
    blocked.resize(nodes.len(), false);
    for i in cand {
        if blocked[i] {
            continue;
        }
        let mut a = real_parent(nodes, i);
        let mut inside_kept = false;
        while a != NONE {
            if keep[a as usize] {
                inside_kept = true;
                break;
            }
            a = real_parent(nodes, a as usize);
        }
        if inside_kept {
            continue;
        }
        keep[i] = true;
        let mut a = i as u32;
        while a != NONE && !blocked[a as usize] {
            blocked[a as usize] = true;
            a = real_parent(nodes, a as usize);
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
                let fast = stable_regions(&map, max, &p, &mut s);
                let q = s.q.clone();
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
                    let d = stable_regions(&map, max, &MserParams { disjoint: true, ..p }, &mut s);
                    let mut got_d: Vec<(u16, Vec<usize>)> =
                        d.iter().map(|r| (r.level, pixels_of(&s.q, w, h, r))).collect();
                    got_d.sort();
                    taken.sort();
                    assert!(taken.len() < want.len(), "nested regions exist");
                    assert_eq!(got_d, taken, "disjoint: seed {seed}, delta {delta}");
                } else {
                    // Diversity only removes regions, and no kept region nests in another
                    // kept one of almost the same area.
                    let all =
                        stable_regions(&map, max, &MserParams { min_diversity: 0.0, ..p }, &mut s);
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
        let r = stable_regions(&map, 1.0, &p, &mut MserScratch::default());
        assert_eq!(r.len(), 1, "{r:?}");
        assert_eq!(r[0].area, 36);
    }
}

//! Drone–drone broad phase: sort-and-sweep along a fixed oblique axis, then union-find islands.
//!
//! Refreshed every few firmware ticks. Each drone's sphere is grown by what it can travel before
//! the next refresh (speed · interval + a slack), so every pair that can touch meanwhile is found.
//! The sweep axis is a fixed generic direction, not x: swarms stand on axis-aligned grids, whose
//! columns would all share one x and defeat a sweep along x.

use swarmdeck_firmware::math::Vec3;

/// Unit sweep direction (a generic direction: no lattice of small integers projects onto it twice).
const SWEEP_AXIS: Vec3 = Vec3::new(0.806_225_8, 0.534_125_6, 0.254_500_6);

/// Groups of drones that may touch within the next tick, with the candidate pairs.
#[derive(Clone, Debug, Default)]
pub(crate) struct Islands {
    /// Member drone indices, island after island, each island sorted ascending.
    pub members: Vec<u32>,
    /// `members[starts[i]..starts[i + 1]]` is island `i`.
    pub starts: Vec<u32>,
    /// Candidate pairs as local indices into the island's members, island after island.
    pub pairs: Vec<(u32, u32)>,
    /// `pairs[pair_starts[i]..pair_starts[i + 1]]` belong to island `i`.
    pub pair_starts: Vec<u32>,
}

impl Islands {
    pub fn count(&self) -> usize {
        self.starts.len().saturating_sub(1)
    }
}

/// Reusable buffers of the broad phase (no allocation once warm).
#[derive(Clone, Debug, Default)]
pub(crate) struct BroadPhase {
    order: Vec<u32>,
    key: Vec<f32>,
    center: Vec<Vec3>,
    radius: Vec<f32>,
    pairs: Vec<(u32, u32)>,
    parent: Vec<u32>,
    island_id: Vec<u32>,
}

fn key_less_cmp(key: &[f32], a: u32, b: u32) -> core::cmp::Ordering {
    key[a as usize].total_cmp(&key[b as usize]).then(a.cmp(&b))
}

/// Sorts `order` by `(key, index)`; gives up (returning `false`, `order` still a permutation)
/// after about 8 moves per element.
fn insertion_sort(order: &mut [u32], key: &[f32]) -> bool {
    let limit = 8 * order.len() + 64;
    let mut moves = 0;
    for i in 1..order.len() {
        let x = order[i];
        let mut j = i;
        while j > 0 && key_less_cmp(key, x, order[j - 1]).is_lt() {
            order[j] = order[j - 1];
            j -= 1;
            moves += 1;
        }
        order[j] = x;
        if moves > limit {
            return false;
        }
    }
    true
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

impl BroadPhase {
    /// Sets the spheres (centre [m], grown radius [m]) of all drones.
    pub fn set_spheres(&mut self, spheres: impl Iterator<Item = (Vec3, f32)>) {
        self.center.clear();
        self.radius.clear();
        for (c, r) in spheres {
            self.center.push(c);
            self.radius.push(r);
        }
    }

    /// Finds overlapping pairs and groups them into `out` (deterministic: depends only on the
    /// spheres).
    pub fn compute(&mut self, out: &mut Islands) {
        let n = self.center.len();
        self.key.clear();
        self.key.extend(
            self.center
                .iter()
                .zip(&self.radius)
                .map(|(c, r)| c.dot(SWEEP_AXIS) - r),
        );
        if self.order.len() != n {
            self.order.clear();
            self.order.extend(0..n as u32);
        }
        let key = &self.key;
        // Nearly sorted from the previous refresh: insertion sort is about linear; if it has to
        // move too much (first call, big reshuffle) fall back to pdqsort. Ties break by index, so
        // the order is unique whichever sort produced it.
        if !insertion_sort(&mut self.order, key) {
            self.order
                .sort_unstable_by(|&a, &b| key_less_cmp(key, a, b));
        }
        self.pairs.clear();
        for (ai, &i) in self.order.iter().enumerate() {
            let (ci, ri) = (self.center[i as usize], self.radius[i as usize]);
            let hi = ci.dot(SWEEP_AXIS) + ri;
            for &j in &self.order[ai + 1..] {
                if self.key[j as usize] > hi {
                    break;
                }
                let rr = ri + self.radius[j as usize];
                if (self.center[j as usize] - ci).norm_squared() < rr * rr {
                    self.pairs.push((i.min(j), i.max(j)));
                }
            }
        }
        out.members.clear();
        out.starts.clear();
        out.pairs.clear();
        out.pair_starts.clear();
        if self.pairs.is_empty() {
            return;
        }
        self.pairs.sort_unstable();
        self.parent.clear();
        self.parent.extend(0..n as u32);
        for &(a, b) in &self.pairs {
            let (ra, rb) = (find(&mut self.parent, a), find(&mut self.parent, b));
            if ra != rb {
                // The smaller index is the root: roots (and so island order) are deterministic.
                let (lo, hi) = (ra.min(rb), ra.max(rb));
                self.parent[hi as usize] = lo;
            }
        }
        // Islands numbered by their smallest member; members listed ascending.
        let mut in_pair = vec![false; n];
        for &(a, b) in &self.pairs {
            in_pair[a as usize] = true;
            in_pair[b as usize] = true;
        }
        self.island_id.clear();
        self.island_id.resize(n, u32::MAX);
        let mut root_island: Vec<u32> = vec![u32::MAX; n];
        let mut count = 0u32;
        for i in 0..n as u32 {
            if !in_pair[i as usize] {
                continue;
            }
            let r = find(&mut self.parent, i);
            if root_island[r as usize] == u32::MAX {
                root_island[r as usize] = count;
                count += 1;
            }
            self.island_id[i as usize] = root_island[r as usize];
        }
        let mut per_island: Vec<Vec<u32>> = vec![Vec::new(); count as usize];
        for i in 0..n as u32 {
            let id = self.island_id[i as usize];
            if id != u32::MAX {
                per_island[id as usize].push(i);
            }
        }
        let mut pairs_per_island: Vec<Vec<(u32, u32)>> = vec![Vec::new(); count as usize];
        for &(a, b) in &self.pairs {
            let id = self.island_id[a as usize] as usize;
            let m = &per_island[id];
            let la = m.binary_search(&a).unwrap_or(0) as u32;
            let lb = m.binary_search(&b).unwrap_or(0) as u32;
            pairs_per_island[id].push((la, lb));
        }
        for (m, p) in per_island.iter().zip(&pairs_per_island) {
            out.starts.push(out.members.len() as u32);
            out.members.extend_from_slice(m);
            out.pair_starts.push(out.pairs.len() as u32);
            out.pairs.extend_from_slice(p);
        }
        out.starts.push(out.members.len() as u32);
        out.pair_starts.push(out.pairs.len() as u32);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_touching_groups_only() {
        let mut bp = BroadPhase::default();
        let spheres = [
            (Vec3::new(0.0, 0.0, 0.0), 0.06),
            (Vec3::new(5.0, 0.0, 0.0), 0.06),
            (Vec3::new(0.1, 0.0, 0.0), 0.06),
            (Vec3::new(0.2, 0.0, 0.0), 0.06),
            (Vec3::new(5.0, 0.11, 0.0), 0.06),
            (Vec3::new(9.0, 0.0, 0.0), 0.06),
        ];
        bp.set_spheres(spheres.into_iter());
        let mut isl = Islands::default();
        bp.compute(&mut isl);
        assert_eq!(isl.count(), 2);
        assert_eq!(&isl.members[..], &[0, 2, 3, 1, 4]);
        assert_eq!(&isl.starts[..], &[0, 3, 5]);
        assert_eq!(&isl.pairs[..], &[(0, 1), (1, 2), (0, 1)]);
    }

    #[test]
    fn grid_has_no_pairs() {
        let mut bp = BroadPhase::default();
        bp.set_spheres((0..1024).map(|i| (Vec3::new((i % 32) as f32, (i / 32) as f32, 0.6), 0.06)));
        let mut isl = Islands::default();
        bp.compute(&mut isl);
        assert_eq!(isl.count(), 0);
    }
}

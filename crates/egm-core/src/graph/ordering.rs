//! A fill-reducing elimination order for the sparse Cholesky factorisation (the
//! `nalgebra-sparse` factoriser takes the matrix as given): greedy minimum degree on the
//! graph of pose variables. Pose graphs are nearly planar, where minimum degree keeps the
//! fill close to linear; the chronological order would fill every column that a loop
//! spans.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashSet};

/// The order in which to eliminate `n` vertices with the given undirected edges:
/// `order[k]` is the vertex eliminated k-th.
pub fn minimum_degree(n: usize, edges: impl IntoIterator<Item = (usize, usize)>) -> Vec<usize> {
    let mut adj: Vec<HashSet<usize>> = vec![HashSet::new(); n];
    for (a, b) in edges {
        if a != b && a < n && b < n {
            adj[a].insert(b);
            adj[b].insert(a);
        }
    }
    let mut heap: BinaryHeap<Reverse<(usize, usize)>> =
        (0..n).map(|v| Reverse((adj[v].len(), v))).collect();
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    while let Some(Reverse((deg, v))) = heap.pop() {
        if done[v] || deg != adj[v].len() {
            continue; // stale entry
        }
        done[v] = true;
        order.push(v);
        let nbrs: Vec<usize> = adj[v].drain().collect();
        for &u in &nbrs {
            adj[u].remove(&v);
        }
        // The eliminated vertex's neighbours become a clique.
        for (i, &u) in nbrs.iter().enumerate() {
            for &w in &nbrs[i + 1..] {
                if adj[u].insert(w) {
                    adj[w].insert(u);
                }
            }
        }
        for &u in &nbrs {
            heap.push(Reverse((adj[u].len(), u)));
        }
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_star_eliminates_its_leaves_first_and_covers_every_vertex() {
        // Vertex 0 joined to 1..6: eliminating 0 first would make a clique of six.
        let edges: Vec<(usize, usize)> = (1..7).map(|k| (0, k)).collect();
        let order = minimum_degree(7, edges);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..7).collect::<Vec<_>>());
        assert_ne!(order[0], 0);
    }
}

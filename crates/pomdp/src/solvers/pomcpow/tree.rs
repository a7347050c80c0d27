//! POMCPOW's search tree (POMCPOW.jl's `tree.jl`): observation nodes with their weighted
//! state buckets and action nodes, in flat `Vec`s addressed by `u32` ids. Children are
//! linked lists: the action children of a node in insertion order (action widening adds
//! them one at a time), the observation children of an action node newest first.

use super::super::{NONE, backup, parent_share};
use rand::{Rng, RngExt};

/// An observation node `hao` (or the root).
#[derive(Clone, Copy, Debug)]
pub(super) struct HNode {
    /// Visits `N(h)`.
    pub n: u32,
    /// Action children, a linked list in insertion order.
    pub first_action: u32,
    last_action: u32,
    /// Number of action children.
    pub num_actions: u32,
    /// `M(hao)`: how often widening produced this observation (selection weight).
    m: u32,
    /// Next observation child of the same action node.
    next_sibling: u32,
}

/// An action node `ha`.
#[derive(Clone, Copy, Debug)]
pub(super) struct ANode {
    /// Visits `N(h, a)`.
    pub n: u32,
    /// Value estimate `Q(h, a)`.
    pub q: f64,
    next_sibling: u32,
    /// Observation children, a linked list (newest first).
    pub first_child: u32,
    /// Number of observation children.
    pub num_children: u32,
    /// Sum of the children's `m`.
    m_total: u32,
}

/// The weighted (state, reward) bucket `B(hao), W(hao)` of an observation node, with
/// cumulative weights for sampling by bisection.
pub(super) struct Bucket<S> {
    pub entries: Vec<(S, f64)>,
    pub cum: Vec<f64>,
}

impl<S> Bucket<S> {
    pub fn new() -> Self {
        Bucket {
            entries: Vec::new(),
            cum: Vec::new(),
        }
    }

    /// Adds `(s, r)` with weight `w` (already sanitised: finite, >= 0).
    #[inline]
    pub fn push(&mut self, s: S, r: f64, w: f64) {
        let total = self.cum.last().copied().unwrap_or(0.0);
        self.entries.push((s, r));
        self.cum.push(total + w);
    }

    /// Index of an entry drawn with probability proportional to its weight; the last entry
    /// when all weights are zero.
    #[inline]
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> usize {
        let last = self.entries.len() - 1;
        let total = self.cum[last];
        if !(total > 0.0 && total.is_finite()) {
            return last;
        }
        let u = rng.random::<f64>() * total;
        self.cum.partition_point(|&c| c <= u).min(last)
    }

    fn clear(&mut self) {
        self.entries.clear();
        self.cum.clear();
    }
}

/// The tree. Vectors (and each bucket's vectors) are cleared, not freed, so once they have
/// reached their working size building a tree allocates nothing.
pub(super) struct Tree<S, A, O> {
    hnodes: Vec<HNode>,
    /// Observation label of node `h` at index `h - 1` (the root has none).
    labels: Vec<O>,
    /// Bucket of node `h` at index `h - 1`; may be longer than the tree (kept between
    /// searches for their capacity).
    buckets: Vec<Bucket<S>>,
    anodes: Vec<ANode>,
    /// Action of action node `an` at index `an`.
    actions: Vec<A>,
    /// Deepest observation node, in steps from the root.
    depth: usize,
}

impl<S, A, O> Tree<S, A, O> {
    /// The root's id.
    pub const ROOT: u32 = 0;

    pub fn new() -> Self {
        Tree {
            hnodes: Vec::new(),
            labels: Vec::new(),
            buckets: Vec::new(),
            anodes: Vec::new(),
            actions: Vec::new(),
            depth: 0,
        }
    }

    /// Clears the tree (keeping every capacity) and adds a root without children.
    pub fn reset_to_root(&mut self) {
        let used = self.hnodes.len().saturating_sub(1);
        for b in &mut self.buckets[..used] {
            b.clear();
        }
        self.hnodes.clear();
        self.labels.clear();
        self.anodes.clear();
        self.actions.clear();
        self.depth = 0;
        self.push_hnode();
    }

    fn push_hnode(&mut self) -> u32 {
        let id = self.hnodes.len() as u32;
        self.hnodes.push(HNode {
            n: 0,
            first_action: NONE,
            last_action: NONE,
            num_actions: 0,
            m: 0,
            next_sibling: NONE,
        });
        id
    }

    /// Observation and action nodes.
    pub fn counts(&self) -> (usize, usize) {
        (self.hnodes.len(), self.anodes.len())
    }

    /// Deepest observation node, in steps from the root.
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// Observation node `h`.
    #[inline(always)]
    pub fn node(&self, h: u32) -> HNode {
        self.hnodes[h as usize]
    }

    /// Action node `an`.
    #[inline(always)]
    pub fn anode(&self, an: u32) -> ANode {
        self.anodes[an as usize]
    }

    /// The action of action node `an`.
    #[inline(always)]
    pub fn action(&self, an: u32) -> &A {
        &self.actions[an as usize]
    }

    /// The observation label of the non-root node `h`.
    #[inline(always)]
    pub fn label(&self, h: u32) -> &O {
        &self.labels[h as usize - 1]
    }

    /// Action children of `h` as `(id, n, q)`, in insertion order.
    #[inline(always)]
    pub fn children(&self, h: u32) -> ActionIter<'_> {
        ActionIter {
            anodes: &self.anodes,
            next: self.hnodes[h as usize].first_action,
        }
    }

    /// Appends action `a` to node `h`, starting at the prior `(n0, q0)`; `N(h)` grows by
    /// what the prior adds to the parent.
    #[inline]
    pub fn add_action(&mut self, h: u32, a: A, (n0, q0): (u32, f64), counts_in_parent: bool) {
        let id = self.anodes.len() as u32;
        self.anodes.push(ANode {
            n: n0,
            q: q0,
            next_sibling: NONE,
            first_child: NONE,
            num_children: 0,
            m_total: 0,
        });
        self.actions.push(a);
        let last = self.hnodes[h as usize].last_action;
        if last == NONE {
            self.hnodes[h as usize].first_action = id;
        } else {
            self.anodes[last as usize].next_sibling = id;
        }
        let node = &mut self.hnodes[h as usize];
        node.last_action = id;
        node.num_actions += 1;
        node.n = node
            .n
            .saturating_add(parent_share(n0, q0, counts_in_parent));
    }

    /// The observation child of action node `an` labelled `obs`, if any.
    #[inline]
    pub fn find_child(&self, an: u32, obs: &O) -> Option<u32>
    where
        O: PartialEq,
    {
        let mut k = self.anodes[an as usize].first_child;
        while k != NONE {
            if self.labels[k as usize - 1] == *obs {
                return Some(k);
            }
            k = self.hnodes[k as usize].next_sibling;
        }
        None
    }

    /// Adds an observation child below action node `an`, not yet labelled: [`Tree::label_new`]
    /// must follow before the tree is used again.
    #[inline]
    pub fn add_child(&mut self, an: u32) -> u32 {
        let child = self.push_hnode();
        let a = &mut self.anodes[an as usize];
        self.hnodes[child as usize].next_sibling = a.first_child;
        a.first_child = child;
        a.num_children += 1;
        child
    }

    /// Labels the newest node `child` (at `depth` steps from the root) with `obs` and
    /// readies its bucket.
    #[inline]
    pub fn label_new(&mut self, child: u32, obs: O, depth: usize) {
        debug_assert_eq!(child as usize, self.labels.len() + 1);
        self.labels.push(obs);
        if self.buckets.len() < child as usize {
            self.buckets.push(Bucket::new());
        }
        if depth > self.depth {
            self.depth = depth;
        }
    }

    /// Counts one more widening draw of observation child `child` of action node `an`.
    #[inline(always)]
    pub fn count_draw(&mut self, an: u32, child: u32) {
        self.hnodes[child as usize].m += 1;
        self.anodes[an as usize].m_total += 1;
    }

    /// The observation child of `an` drawn with probability `M(hao) / sum M` (one random
    /// draw). `an` must have a child that was drawn.
    #[inline]
    pub fn draw_child<R: Rng + ?Sized>(&self, an: u32, rng: &mut R) -> u32 {
        let anode = &self.anodes[an as usize];
        let mut u = rng.random_range(0..anode.m_total);
        let mut k = anode.first_child;
        loop {
            let m = self.hnodes[k as usize].m;
            if u < m {
                return k;
            }
            u -= m;
            k = self.hnodes[k as usize].next_sibling;
        }
    }

    /// The bucket of the non-root node `h`.
    #[inline(always)]
    pub fn bucket_mut(&mut self, h: u32) -> &mut Bucket<S> {
        &mut self.buckets[h as usize - 1]
    }

    /// The bucket of the non-root node `h`.
    #[cfg(test)]
    pub fn bucket(&self, h: u32) -> &Bucket<S> {
        &self.buckets[h as usize - 1]
    }

    /// Backs up the return of one simulation along `path` (observation node, action node,
    /// reward), from the leaf value `leaf` up, with discount `gamma`.
    #[inline]
    pub fn backup(&mut self, path: &[(u32, u32, f64)], leaf: f64, gamma: f64) {
        let mut g = leaf;
        for &(h, an, r) in path.iter().rev() {
            g = r + gamma * g;
            let a = &mut self.anodes[an as usize];
            backup(&mut a.n, &mut a.q, g);
            let node = &mut self.hnodes[h as usize];
            node.n = node.n.saturating_add(1);
        }
    }
}

/// Walks an action-children linked list, yielding `(id, n, q)`.
#[derive(Clone)]
pub(super) struct ActionIter<'a> {
    anodes: &'a [ANode],
    next: u32,
}

impl Iterator for ActionIter<'_> {
    type Item = (u32, u32, f64);

    #[inline(always)]
    fn next(&mut self) -> Option<Self::Item> {
        if self.next == NONE {
            return None;
        }
        let id = self.next;
        let a = &self.anodes[id as usize];
        self.next = a.next_sibling;
        Some((id, a.n, a.q))
    }
}

//! POMCP's search tree: history nodes and action nodes in flat `Vec`s addressed by `u32`
//! ids. Every history node is expanded with all actions at once, so its action nodes are
//! consecutive (UCB scans a contiguous slice); the observation children of an action node
//! form a linked list, newest first.

use super::super::{NONE, backup, parent_share};

/// A history node: reached by an observation from its parent action node.
#[derive(Clone, Copy, Debug)]
pub(super) struct HNode {
    /// Visits `N(h)`.
    pub n: u32,
    /// Id of the first of its `|A|` consecutive action nodes (`NONE` until expanded).
    pub first_action: u32,
    /// Next observation child of the same action node.
    next_sibling: u32,
}

/// An action node `(h, a)`.
#[derive(Clone, Copy, Debug)]
pub(super) struct ANode {
    /// Visits `N(h, a)`.
    pub n: u32,
    /// Value estimate `Q(h, a)`.
    pub q: f64,
    /// Head of the list of observation children.
    first_child: u32,
}

/// The tree. The vectors are cleared, not freed, so once they have reached their working
/// size building a tree allocates nothing.
pub(super) struct Tree<O> {
    hnodes: Vec<HNode>,
    /// Observation label of history node `h`, at index `h - 1` (the root has none).
    labels: Vec<O>,
    anodes: Vec<ANode>,
    /// Deepest history node, in steps from the root.
    depth: usize,
}

/// Work list of [`Tree::copy_subtree`]: (old history node, new history node, depth below
/// the new root). Kept with the spare tree so that its capacity survives too.
pub(super) type CopyStack = Vec<(u32, u32, usize)>;

impl<O> Tree<O> {
    /// The root's id.
    pub const ROOT: u32 = 0;

    pub fn new() -> Self {
        Tree {
            hnodes: Vec::new(),
            labels: Vec::new(),
            anodes: Vec::new(),
            depth: 0,
        }
    }

    /// Drops every node (keeping the capacity).
    pub fn clear(&mut self) {
        self.hnodes.clear();
        self.labels.clear();
        self.anodes.clear();
        self.depth = 0;
    }

    /// Clears the tree and adds an unexpanded root.
    pub fn reset_to_root(&mut self) {
        self.clear();
        self.hnodes.push(HNode {
            n: 0,
            first_action: NONE,
            next_sibling: NONE,
        });
    }

    pub fn is_empty(&self) -> bool {
        self.hnodes.is_empty()
    }

    /// History and action nodes.
    pub fn counts(&self) -> (usize, usize) {
        (self.hnodes.len(), self.anodes.len())
    }

    /// Deepest history node, in steps from the root.
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// History node `h`.
    #[inline(always)]
    pub fn node(&self, h: u32) -> HNode {
        self.hnodes[h as usize]
    }

    /// The `na` action nodes of the expanded history node `h`.
    #[inline(always)]
    pub fn actions(&self, h: u32, na: u32) -> &[ANode] {
        let first = self.hnodes[h as usize].first_action;
        &self.anodes[first as usize..(first + na) as usize]
    }

    /// Expands history node `h` with one action node per `(n0, q0)` of `priors`, in order;
    /// `N(h)` starts at what they add to the parent (see `prior_counts_in_parent`).
    #[inline]
    pub fn expand(
        &mut self,
        h: u32,
        priors: impl Iterator<Item = (u32, f64)>,
        prior_counts_in_parent: bool,
    ) {
        let first = self.anodes.len() as u32;
        let mut n_sum = 0u32;
        for (n0, q0) in priors {
            n_sum = n_sum.saturating_add(parent_share(n0, q0, prior_counts_in_parent));
            self.anodes.push(ANode {
                n: n0,
                q: q0,
                first_child: NONE,
            });
        }
        let node = &mut self.hnodes[h as usize];
        node.first_action = first;
        node.n = n_sum;
    }

    /// Adds an unexpanded history node below action node `an` with label `obs`, at `depth`
    /// steps from the root, and returns its id.
    #[inline]
    pub fn add_child(&mut self, an: u32, obs: O, depth: usize) -> u32 {
        let new = self.hnodes.len() as u32;
        let a = &mut self.anodes[an as usize];
        self.hnodes.push(HNode {
            n: 0,
            first_action: NONE,
            next_sibling: a.first_child,
        });
        a.first_child = new;
        self.labels.push(obs);
        if depth > self.depth {
            self.depth = depth;
        }
        new
    }

    /// The observation child of action node `an` labelled `obs`, if any.
    #[inline]
    pub fn find_child(&self, an: u32, obs: &O) -> Option<u32>
    where
        O: PartialEq,
    {
        let mut child = self.anodes[an as usize].first_child;
        while child != NONE {
            if self.labels[child as usize - 1] == *obs {
                return Some(child);
            }
            child = self.hnodes[child as usize].next_sibling;
        }
        None
    }

    /// The history node reached from `h` by its `k`-th action and observation `obs`.
    pub fn child(&self, h: u32, k: u32, obs: &O) -> Option<u32>
    where
        O: PartialEq,
    {
        let node = self.hnodes.get(h as usize)?;
        if node.first_action == NONE {
            return None;
        }
        self.find_child(node.first_action + k, obs)
    }

    /// Backs up the return of one simulation along `path` (history node, action node,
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

    /// Replaces `into` by a copy of the subtree under history node `top` (each node of
    /// which has `na` actions when expanded), with `top` as its root: every count and
    /// value is kept and children lists keep their order. Used to re-root the tree after a
    /// real step: the caller swaps the copy in and keeps the old tree as the next spare.
    pub fn copy_subtree(&self, top: u32, na: u32, into: &mut Self, stack: &mut CopyStack)
    where
        O: Clone,
    {
        into.clear();
        stack.clear();
        into.hnodes.push(HNode {
            n: self.hnodes[top as usize].n,
            first_action: NONE,
            next_sibling: NONE,
        });
        stack.push((top, Self::ROOT, 0));
        let mut deepest = 0;
        while let Some((old, new, depth)) = stack.pop() {
            deepest = deepest.max(depth);
            let of = self.hnodes[old as usize].first_action;
            if of == NONE {
                continue;
            }
            let nf = into.anodes.len() as u32;
            into.hnodes[new as usize].first_action = nf;
            for a in &self.anodes[of as usize..(of + na) as usize] {
                into.anodes.push(ANode {
                    n: a.n,
                    q: a.q,
                    first_child: NONE,
                });
            }
            for k in 0..na {
                let mut c = self.anodes[(of + k) as usize].first_child;
                let mut tail = NONE;
                while c != NONE {
                    let id = into.hnodes.len() as u32;
                    let old_child = self.hnodes[c as usize];
                    into.hnodes.push(HNode {
                        n: old_child.n,
                        first_action: NONE,
                        next_sibling: NONE,
                    });
                    into.labels.push(self.labels[c as usize - 1].clone());
                    if tail == NONE {
                        into.anodes[(nf + k) as usize].first_child = id;
                    } else {
                        into.hnodes[tail as usize].next_sibling = id;
                    }
                    tail = id;
                    stack.push((c, id, depth + 1));
                    c = old_child.next_sibling;
                }
            }
        }
        into.depth = deepest;
    }
}

//! Each particle's path as a shared tree (GMapping's trajectory tree): a node per update,
//! pointing at its parent, so resampling copies one pointer per particle.

use crate::geometry::Pose2;
use std::sync::Arc;

pub struct TrajectoryNode {
    pub pose: Pose2,
    pub parent: Option<Arc<TrajectoryNode>>,
}

impl TrajectoryNode {
    pub fn new(pose: Pose2, parent: Option<Arc<TrajectoryNode>>) -> Arc<Self> {
        Arc::new(TrajectoryNode { pose, parent })
    }

    /// Poses from the root (update 0) to this node.
    pub fn path(self: &Arc<Self>) -> Vec<Pose2> {
        let mut out = Vec::new();
        let mut node = Some(self);
        while let Some(n) = node {
            out.push(n.pose);
            node = n.parent.as_ref();
        }
        out.reverse();
        out
    }
}

impl Drop for TrajectoryNode {
    // Unlinks the chain iteratively: a recursive drop of a long path would overflow the stack.
    fn drop(&mut self) {
        let mut next = self.parent.take();
        while let Some(node) = next {
            match Arc::try_unwrap(node) {
                Ok(mut n) => next = n.parent.take(),
                Err(_) => break,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_chains_drop_without_overflow() {
        let mut node = TrajectoryNode::new(Pose2::IDENTITY, None);
        for i in 0..200_000 {
            node = TrajectoryNode::new(Pose2::new(i as f64, 0.0, 0.0), Some(node));
        }
        assert_eq!(node.path().len(), 200_001);
        drop(node);
    }
}

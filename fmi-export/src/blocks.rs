//! The storage of a model's block ports: one array of N = `samples_per_step` values per port
//! of the model's table ([`crate::Blocks::ports`]), addressed by value reference. A model holds
//! one and hands it to the layer ([`crate::CoSimModel::blocks`]); the layer resizes it, fills
//! the input blocks, checks counts, copies values in and out and saves it in FMU states, so a
//! model only reads its input blocks and writes its output blocks in its step.

use crate::{BlockPort, CoSimModel};

/// The default holds no ports.
#[derive(Clone, Debug, Default)]
pub struct BlockPorts {
    ports: &'static [BlockPort],
    data: Vec<Vec<f64>>,
}

impl BlockPorts {
    /// One element per port (N = 1: each block is its scalar).
    pub fn new(ports: &'static [BlockPort]) -> BlockPorts {
        BlockPorts {
            ports,
            data: vec![vec![0.0]; ports.len()],
        }
    }

    /// N, the elements of every port.
    #[inline]
    pub fn samples(&self) -> usize {
        self.data.first().map_or(1, Vec::len)
    }

    /// Gives every port `n` ≥ 1 elements, all 0.
    pub fn resize(&mut self, n: usize) {
        self.data = vec![vec![0.0; n]; self.ports.len()];
    }

    /// The position of the port `vr` in the table. A value reference that is no block port
    /// of the model is a bug in the model's code: it panics, naming it (the export layer turns
    /// a panic into an error status).
    #[inline]
    fn index(&self, vr: u32) -> usize {
        match self.ports.iter().position(|p| p.var.vr == vr) {
            Some(i) => i,
            None => panic!("value reference {vr} is not a block port of this model"),
        }
    }

    /// The elements of the port `vr`.
    #[inline]
    pub fn get(&self, vr: u32) -> &[f64] {
        &self.data[self.index(vr)]
    }

    #[inline]
    pub fn get_mut(&mut self, vr: u32) -> &mut [f64] {
        let i = self.index(vr);
        &mut self.data[i]
    }

    /// Distinct ports at once (e.g. an input block read and an output block written in the
    /// same loop); the same port twice panics.
    pub fn disjoint_mut<const K: usize>(&mut self, vrs: [u32; K]) -> [&mut [f64]; K] {
        let idx = vrs.map(|vr| self.index(vr));
        match self.data.get_disjoint_mut(idx) {
            Ok(v) => v.map(Vec::as_mut_slice),
            Err(_) => panic!("block ports {vrs:?} requested twice"),
        }
    }
}

/// The layer's access to a model's block ports by value reference.
pub(crate) trait ModelBlocks: CoSimModel {
    /// The elements of the port `vr`. Only reached for the ports of `Self::BLOCKS`, which a
    /// model declaring them must hold ([`CoSimModel::blocks`]).
    fn block(&self, vr: u32) -> &[f64] {
        self.blocks().expect(MISSING).get(vr)
    }

    fn block_mut(&mut self, vr: u32) -> &mut [f64] {
        self.blocks_mut().expect(MISSING).get_mut(vr)
    }

    /// Every port gets `n` elements (nothing to do without ports).
    fn resize_blocks(&mut self, n: usize) {
        if let Some(b) = self.blocks_mut() {
            b.resize(n);
        }
    }
}

impl<M: CoSimModel> ModelBlocks for M {}

const MISSING: &str = "the model declares block ports but holds no BlockPorts (CoSimModel::blocks)";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Causality, VarType, Variability, Variable};

    const fn port(name: &'static str, vr: u32, causality: Causality) -> BlockPort {
        BlockPort {
            var: Variable {
                name,
                vr,
                ty: VarType::Real,
                causality,
                variability: Variability::Continuous,
                start: None,
                min: None,
                max: None,
            },
            scalar: None,
        }
    }

    const PORTS: &[BlockPort] = &[
        port("u_block", 7, Causality::Input),
        port("y_block", 9, Causality::Output),
    ];

    #[test]
    fn ports_resize_together_and_are_addressed_by_value_reference() {
        let mut b = BlockPorts::new(PORTS);
        assert_eq!(
            (b.samples(), b.get(7), b.get(9)),
            (1, &[0.0][..], &[0.0][..])
        );
        b.resize(3);
        b.get_mut(7).copy_from_slice(&[1.0, 2.0, 3.0]);
        let [u, y] = b.disjoint_mut([7, 9]);
        y.iter_mut().zip(u.iter()).for_each(|(y, u)| *y = 2.0 * u);
        assert_eq!((b.samples(), b.get(9)), (3, &[2.0, 4.0, 6.0][..]));
        assert_eq!(BlockPorts::new(&[]).samples(), 1);
    }

    #[test]
    #[should_panic(expected = "value reference 8 is not a block port")]
    fn an_unknown_port_is_a_bug_not_a_fallback() {
        BlockPorts::new(PORTS).get(8);
    }

    #[test]
    #[should_panic(expected = "requested twice")]
    fn the_same_port_twice_is_a_bug() {
        BlockPorts::new(PORTS).disjoint_mut([7, 7]);
    }
}

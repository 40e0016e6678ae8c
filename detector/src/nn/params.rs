//! Named parameters in one flat buffer, and gradients in the same layout.
//!
//! A model registers each tensor once (name, shape, initialisation); layers keep the returned
//! [`ParamId`] and index the flat buffer with it. One flat buffer makes the optimiser, the gradient
//! reduction across threads and the file I/O single loops over a slice.

use std::ops::{Deref, Range};
use std::sync::atomic::{AtomicU64, Ordering};

use rand_chacha::ChaCha8Rng;

use super::init::Init;
use crate::{Error, Result};

/// Where one parameter tensor lives in the flat buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParamId {
    offset: usize,
    len: usize,
}

impl ParamId {
    /// The index range of this tensor in the flat buffer.
    pub fn range(self) -> Range<usize> {
        self.offset..self.offset + self.len
    }
}

/// A parameter tensor's name and shape (row-major, PyTorch's layout: a linear weight is
/// `[out, in]`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamSpec {
    name: String,
    shape: Vec<usize>,
    id: ParamId,
}

impl ParamSpec {
    /// The tensor's name (PyTorch's `state_dict` key for the reference model).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The tensor's shape.
    pub fn shape(&self) -> &[usize] {
        &self.shape
    }

    /// Where the tensor lives in the flat buffer.
    pub fn id(&self) -> ParamId {
        self.id
    }
}

/// Source of [`ParamStore::generation`] values: unique across all stores of the process.
static GENERATIONS: AtomicU64 = AtomicU64::new(1);

fn next_generation() -> u64 {
    GENERATIONS.fetch_add(1, Ordering::Relaxed)
}

/// All parameters of a model: specs in registration order and one flat f32 buffer.
#[derive(Clone, Debug)]
pub struct ParamStore {
    specs: Vec<ParamSpec>,
    data: Vec<f32>,
    generation: u64,
}

impl Default for ParamStore {
    fn default() -> Self {
        Self::new()
    }
}

impl ParamStore {
    /// An empty store.
    pub fn new() -> Self {
        Self {
            specs: Vec::new(),
            data: Vec::new(),
            generation: next_generation(),
        }
    }

    /// Registers a tensor named `name` of `shape`, initialised by `init` from `rng`.
    ///
    /// Panics if the name is already taken: names are fixed by the model's code, not by users.
    pub(crate) fn add(
        &mut self,
        name: impl Into<String>,
        shape: &[usize],
        init: Init,
        rng: &mut ChaCha8Rng,
    ) -> ParamId {
        let name = name.into();
        assert!(
            self.specs.iter().all(|s| s.name != name),
            "parameter `{name}` registered twice"
        );
        let len = shape.iter().product();
        let id = ParamId {
            offset: self.data.len(),
            len,
        };
        self.data.resize(self.data.len() + len, 0.0);
        init.fill(&mut self.data[id.range()], rng);
        self.specs.push(ParamSpec {
            name,
            shape: shape.to_vec(),
            id,
        });
        self.generation = next_generation();
        id
    }

    /// The number of scalars in all tensors.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// True when no tensor is registered.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The tensors' specs in registration order.
    pub fn specs(&self) -> &[ParamSpec] {
        &self.specs
    }

    /// Every tensor with its values, in registration order.
    pub fn iter(&self) -> impl Iterator<Item = (&ParamSpec, &[f32])> {
        self.specs.iter().map(|s| (s, &self.data[s.id.range()]))
    }

    /// The spec of the tensor named `name`.
    pub fn spec(&self, name: &str) -> Option<&ParamSpec> {
        self.specs.iter().find(|s| s.name == name)
    }

    /// The values of the tensor named `name`.
    pub fn get(&self, name: &str) -> Result<&[f32]> {
        let id = self.id_of(name)?;
        Ok(&self.data[id.range()])
    }

    /// The values of the tensor named `name`, for editing.
    pub fn get_mut(&mut self, name: &str) -> Result<&mut [f32]> {
        let id = self.id_of(name)?;
        self.generation = next_generation();
        Ok(&mut self.data[id.range()])
    }

    fn id_of(&self, name: &str) -> Result<ParamId> {
        self.spec(name)
            .map(|s| s.id)
            .ok_or_else(|| Error::UnknownParameter {
                name: name.to_owned(),
            })
    }

    /// All values, flat, in registration order.
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }

    /// All values, flat, for editing (the optimiser's view).
    pub fn as_mut_slice(&mut self) -> &mut [f32] {
        self.generation = next_generation();
        &mut self.data
    }

    /// A stamp that changes whenever the values may have changed, unique across all stores of
    /// the process (a clone keeps it, with the same values). Caches derived from the weights (the
    /// transposed copies of the fast inference path) compare it.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// A copy of the values with every matrix transposed (`[out, in]` stored as `[in, out]`, at
    /// the same offset); other tensors copied as they are.
    pub(crate) fn transposed_matrices(&self) -> Vec<f32> {
        let mut t = self.data.clone();
        for spec in &self.specs {
            if let [rows, cols] = spec.shape[..] {
                let src = &self.data[spec.id.range()];
                let dst = &mut t[spec.id.range()];
                for r in 0..rows {
                    for c in 0..cols {
                        dst[c * rows + r] = src[r * cols + c];
                    }
                }
            }
        }
        t
    }

    /// True when `other` has the same tensors (names, shapes, order).
    pub fn same_layout(&self, other: &ParamStore) -> bool {
        self.specs == other.specs
    }
}

/// The parameter values a forward pass reads: the flat buffer and, for the single-window
/// inference path, the same values with every matrix transposed (see
/// [`ParamStore::transposed_matrices`]), which makes products with few rows faster.
#[derive(Clone, Copy, Debug)]
pub struct Weights<'a> {
    values: &'a [f32],
    transposed: Option<&'a [f32]>,
}

impl<'a> Weights<'a> {
    /// The values alone.
    pub fn new(values: &'a [f32]) -> Self {
        Self {
            values,
            transposed: None,
        }
    }

    /// The values and their transposed copy.
    pub(crate) fn with_transposed(values: &'a [f32], transposed: &'a [f32]) -> Self {
        Self {
            values,
            transposed: Some(transposed),
        }
    }

    /// The transposed copy of tensor `id`, when there is one.
    pub(crate) fn transposed(&self, id: ParamId) -> Option<&'a [f32]> {
        self.transposed.map(|t| &t[id.range()])
    }
}

impl Deref for Weights<'_> {
    type Target = [f32];

    fn deref(&self) -> &[f32] {
        self.values
    }
}

impl<'a> From<&'a [f32]> for Weights<'a> {
    fn from(values: &'a [f32]) -> Self {
        Self::new(values)
    }
}

/// Gradients of a loss with respect to every parameter, in the layout of a [`ParamStore`].
///
/// Also holds the per-shard partial gradients that the threads fill before they are summed in a
/// fixed order, so allocating it once and reusing it across steps avoids reallocation.
#[derive(Clone, Debug)]
pub struct Grads {
    specs: Vec<ParamSpec>,
    data: Vec<f32>,
    pub(crate) shards: Vec<Vec<f32>>,
}

impl Grads {
    /// Zero gradients for the parameters of `params`.
    pub fn new(params: &ParamStore) -> Self {
        Self {
            specs: params.specs.clone(),
            data: vec![0.0; params.len()],
            shards: Vec::new(),
        }
    }

    /// All gradient values, flat, in the parameters' order.
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }

    /// All gradient values, flat, for editing (clipping, scaling).
    pub fn as_mut_slice(&mut self) -> &mut [f32] {
        &mut self.data
    }

    /// The gradient of the tensor named `name`.
    pub fn get(&self, name: &str) -> Result<&[f32]> {
        let spec =
            self.specs
                .iter()
                .find(|s| s.name == name)
                .ok_or_else(|| Error::UnknownParameter {
                    name: name.to_owned(),
                })?;
        Ok(&self.data[spec.id.range()])
    }

    /// The Euclidean norm of all gradients together (accumulated in f64).
    pub fn global_norm(&self) -> f64 {
        self.data
            .iter()
            .map(|&g| f64::from(g) * f64::from(g))
            .sum::<f64>()
            .sqrt()
    }

    /// Checks that these gradients belong to `params`.
    pub(crate) fn check_layout(&self, params: &ParamStore) -> Result<()> {
        if self.specs == params.specs {
            Ok(())
        } else {
            Err(Error::LayoutMismatch {
                message: "the gradients were made for a different model".to_owned(),
            })
        }
    }

    /// Makes `count` zeroed shard buffers available and returns them with the final buffer.
    pub(crate) fn prepare_shards(&mut self, count: usize) -> (&mut Vec<f32>, &mut [Vec<f32>]) {
        let len = self.data.len();
        if self.shards.len() < count {
            self.shards.resize_with(count, Vec::new);
        }
        for s in &mut self.shards[..count] {
            s.clear();
            s.resize(len, 0.0);
        }
        (&mut self.data, &mut self.shards[..count])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn tensors_are_found_by_name_in_registration_order() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut store = ParamStore::new();
        let a = store.add("a.weight", &[2, 3], Init::Ones, &mut rng);
        let b = store.add("b", &[4], Init::Zeros, &mut rng);
        assert_eq!(a.range(), 0..6);
        assert_eq!(b.range(), 6..10);
        assert_eq!(store.get("a.weight").unwrap(), &[1.0; 6]);
        let names: Vec<_> = store.iter().map(|(s, _)| s.name().to_owned()).collect();
        assert_eq!(names, ["a.weight", "b"]);
        assert!(matches!(
            store.get("c"),
            Err(Error::UnknownParameter { name }) if name == "c"
        ));
        let g0 = store.generation();
        store.get_mut("b").unwrap()[0] = 2.0;
        assert_ne!(store.generation(), g0);
        // Two stores never share a stamp, even with the same history.
        assert_ne!(
            ParamStore::new().generation(),
            ParamStore::new().generation()
        );
        let w = store.get_mut("a.weight").unwrap();
        w.copy_from_slice(&[0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        let t = store.transposed_matrices();
        // The 2 × 3 weight [[0, 1, 2], [3, 4, 5]] is stored as its 3 × 2 transpose.
        assert_eq!(t[..6], [0.0, 3.0, 1.0, 4.0, 2.0, 5.0]);
        assert_eq!(t[6..], store.as_slice()[6..]);
        let grads = Grads::new(&store);
        assert_eq!(grads.get("b").unwrap().len(), 4);
        assert!(grads.check_layout(&store).is_ok());
        assert!(grads.check_layout(&ParamStore::new()).is_err());
    }
}

//! Parameters to and from safetensors files, bit for bit, refusing any mismatch by name.
//!
//! Tensors are stored as little-endian F32 under their parameter names (PyTorch's `state_dict`
//! keys for the reference model), so a file written here loads in PyTorch with
//! `safetensors.torch.load_file` and the other way round. Writes are atomic: a temporary file in the
//! same folder, flushed, then renamed over the target.

use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

use safetensors::{Dtype, SafeTensors, tensor::TensorView};

use super::params::ParamStore;
use crate::{Error, Result};

/// The safetensors encoding of every tensor of `store`, with optional string metadata.
pub fn to_safetensors_bytes(
    store: &ParamStore,
    metadata: Option<HashMap<String, String>>,
) -> Result<Vec<u8>> {
    let bytes: Vec<Vec<u8>> = store
        .iter()
        .map(|(_, values)| values.iter().flat_map(|v| v.to_le_bytes()).collect())
        .collect();
    let invalid = |e: safetensors::SafeTensorError| Error::Safetensors {
        path: "<memory>".into(),
        message: e.to_string(),
    };
    let mut views = Vec::with_capacity(bytes.len());
    for ((spec, _), data) in store.iter().zip(&bytes) {
        let view = TensorView::new(Dtype::F32, spec.shape().to_vec(), data).map_err(invalid)?;
        views.push((spec.name().to_owned(), view));
    }
    safetensors::serialize(views, metadata).map_err(invalid)
}

/// Writes `bytes` to `path` atomically: a temporary sibling file, synced, then renamed.
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |source| Error::Io {
        path: path.to_owned(),
        source,
    };
    let name = path
        .file_name()
        .map_or_else(|| "weights".into(), |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let written = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = written {
        // Best effort: the temporary file may not exist; the original error is what matters.
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}

/// Saves every tensor of `store` to `path` (atomically).
pub fn save_safetensors(store: &ParamStore, path: &Path) -> Result<()> {
    write_file_atomically(path, &to_safetensors_bytes(store, None)?)
}

/// Replaces the values of every tensor of `store` by those in `path`.
pub fn load_safetensors_into(store: &mut ParamStore, path: &Path) -> Result<()> {
    let bytes = copre_robot::input::read_bounded(
        path,
        copre_robot::input::MAX_RECORDING_BYTES,
        "weights file",
    )
    .map_err(Error::from_read)?;
    load_safetensors_bytes_into(store, &bytes, path)
}

/// Replaces the values of every tensor of `store` by those in the safetensors `bytes` (read from
/// `origin`, which errors name). Refuses, naming the tensor, a missing tensor, a shape or dtype
/// the model does not expect, or a tensor the model does not have; `store` is unchanged then.
pub fn load_safetensors_bytes_into(
    store: &mut ParamStore,
    bytes: &[u8],
    origin: &Path,
) -> Result<()> {
    let file = SafeTensors::deserialize(bytes).map_err(|e| Error::Safetensors {
        path: origin.to_owned(),
        message: e.to_string(),
    })?;
    let mut names = file.names();
    names.sort_unstable();
    if let Some(extra) = names.iter().find(|n| store.spec(n).is_none()) {
        return Err(Error::UnexpectedTensor {
            path: origin.to_owned(),
            name: (*extra).to_owned(),
        });
    }
    let mut views = Vec::with_capacity(store.specs().len());
    for spec in store.specs() {
        let view = file.tensor(spec.name()).map_err(|_| Error::MissingTensor {
            path: origin.to_owned(),
            name: spec.name().to_owned(),
        })?;
        if view.dtype() != Dtype::F32 {
            return Err(Error::WrongDtype {
                path: origin.to_owned(),
                name: spec.name().to_owned(),
                dtype: format!("{:?}", view.dtype()),
            });
        }
        if view.shape() != spec.shape() {
            return Err(Error::MisshapedTensor {
                path: origin.to_owned(),
                name: spec.name().to_owned(),
                expected: spec.shape().to_vec(),
                got: view.shape().to_vec(),
            });
        }
        views.push((spec.id(), view));
    }
    let flat = store.as_mut_slice();
    for (id, view) in views {
        for (v, b) in flat[id.range()].iter_mut().zip(view.data().chunks_exact(4)) {
            *v = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::init::Init;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn store(seed: u64, second_shape: &[usize]) -> ParamStore {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut s = ParamStore::new();
        s.add("a.weight", &[3, 2], Init::Uniform { bound: 1.0 }, &mut rng);
        s.add("b", second_shape, Init::Uniform { bound: 1.0 }, &mut rng);
        s
    }

    #[test]
    fn bytes_round_trip_bit_for_bit() {
        let mut a = store(1, &[4]);
        a.as_mut_slice()[0] = f32::from_bits(0x0000_0001); // a denormal survives too
        let bytes = to_safetensors_bytes(&a, None).unwrap();
        let mut b = store(2, &[4]);
        load_safetensors_bytes_into(&mut b, &bytes, Path::new("mem")).unwrap();
        let bits = |s: &ParamStore| s.as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
    }

    #[test]
    fn a_misshaped_tensor_is_refused_and_nothing_changes() {
        let bytes = to_safetensors_bytes(&store(1, &[2, 2]), None).unwrap();
        let mut b = store(2, &[4]);
        let before = b.as_slice().to_vec();
        let err = load_safetensors_bytes_into(&mut b, &bytes, Path::new("m")).unwrap_err();
        assert!(
            matches!(&err, Error::MisshapedTensor { name, expected, got, .. }
                if name == "b" && expected == &[4] && got == &[2, 2]),
            "{err}"
        );
        assert_eq!(b.as_slice(), &before[..]);
    }

    #[test]
    fn garbage_is_refused() {
        let mut b = store(2, &[4]);
        let err = load_safetensors_bytes_into(&mut b, b"not a file", Path::new("x")).unwrap_err();
        assert!(matches!(err, Error::Safetensors { .. }), "{err}");
    }
}

//! safetensors bytes that depend only on their content. The safetensors crate writes the
//! metadata from a HashMap, whose order changes from process to process, so the same model
//! saved twice would differ byte for byte; `encode` rewrites the header with every key sorted.

use safetensors::tensor::View;
use std::collections::{BTreeMap, HashMap};

/// `safetensors::serialize` with a canonical header.
pub fn encode<S, V, I>(tensors: I, metadata: HashMap<String, String>) -> Result<Vec<u8>, String>
where
    S: AsRef<str> + Ord + std::fmt::Display,
    V: View,
    I: IntoIterator<Item = (S, V)>,
{
    let bytes = safetensors::serialize(tensors, Some(metadata)).map_err(|e| e.to_string())?;
    sort_header(&bytes)
}

/// The file with its header re-encoded in key order: 8 bytes of header length (little endian),
/// the JSON header padded with spaces to a multiple of 8, then the data, whose offsets the
/// header gives from the data's start, so they stay valid.
fn sort_header(bytes: &[u8]) -> Result<Vec<u8>, String> {
    let short = || "a safetensors encoding shorter than its header".to_string();
    let len: [u8; 8] = bytes.get(..8).ok_or_else(short)?.try_into().map_err(|_| short())?;
    let end = usize::try_from(u64::from_le_bytes(len)).map_err(|_| short())?.checked_add(8).ok_or_else(short)?;
    let header = bytes.get(8..end).ok_or_else(short)?;
    let mut entries: BTreeMap<String, serde_json::Value> =
        serde_json::from_slice(header).map_err(|e| format!("safetensors header: {e}"))?;
    if let Some(meta) = entries.get_mut("__metadata__") {
        let sorted: BTreeMap<String, String> =
            serde_json::from_value(meta.take()).map_err(|e| format!("safetensors metadata: {e}"))?;
        *meta = serde_json::to_value(sorted).map_err(|e| e.to_string())?;
    }
    let mut json = serde_json::to_vec(&entries).map_err(|e| e.to_string())?;
    json.resize(json.len().div_ceil(8) * 8, b' ');
    let mut out = Vec::with_capacity(8 + json.len() + bytes.len() - end);
    out.extend_from_slice(&(json.len() as u64).to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&bytes[end..]);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use safetensors::{tensor::TensorView, Dtype, SafeTensors};

    fn file(keys: &[&str]) -> Vec<u8> {
        let data: Vec<u8> = [1.0f32, 2.0, 3.0].iter().flat_map(|x| x.to_le_bytes()).collect();
        let t = vec![
            ("b", TensorView::new(Dtype::F32, vec![3], &data).unwrap()),
            ("a", TensorView::new(Dtype::F32, vec![1, 3], &data).unwrap()),
        ];
        let meta = keys.iter().map(|k| (k.to_string(), format!("value of {k}"))).collect();
        encode(t, meta).unwrap()
    }

    #[test]
    fn the_same_content_gives_the_same_bytes_and_stays_readable() {
        let keys: Vec<String> = (0..40).map(|i| format!("key{i}")).collect();
        let keys: Vec<&str> = keys.iter().map(String::as_str).collect();
        let first = file(&keys);
        let reversed: Vec<&str> = keys.iter().rev().copied().collect();
        // 40 keys in a fresh HashMap each time: an unsorted header would differ in some try
        for _ in 0..5 {
            assert_eq!(file(&reversed), first);
        }
        let (_, header) = SafeTensors::read_metadata(&first).unwrap();
        assert_eq!(header.metadata().as_ref().unwrap()["key7"], "value of key7");
        let st = SafeTensors::deserialize(&first).unwrap();
        assert_eq!(st.tensor("a").unwrap().shape(), &[1, 3]);
        assert_eq!(st.tensor("b").unwrap().data(), st.tensor("a").unwrap().data());
        assert_eq!(u64::from_le_bytes(first[..8].try_into().unwrap()) % 8, 0);
    }
}

//! [`RecordingMeta`]: what a recording says about itself, stored as the MCAP metadata record
//! named `copre`.

use std::collections::BTreeMap;

/// The version of the layout described in [`crate::recording`]; a reader refuses others.
pub(crate) const FORMAT_VERSION: &str = "1";

const KEY_FORMAT_VERSION: &str = "format_version";
const KEY_ROBOT: &str = "robot";
const KEY_JOINT_NAMES: &str = "joint_names";
const KEY_SAMPLE_PERIOD: &str = "sample_period_secs";
const KEY_PRODUCER: &str = "producer";
const RESERVED_KEYS: [&str; 5] = [
    KEY_FORMAT_VERSION,
    KEY_ROBOT,
    KEY_JOINT_NAMES,
    KEY_SAMPLE_PERIOD,
    KEY_PRODUCER,
];

/// What a recording says about itself.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordingMeta {
    /// The robot, for example `arx_l5` or `g1_right_arm`.
    pub robot: String,
    /// Joint names in the order of every vector in the recording.
    pub joint_names: Vec<String>,
    /// The nominal time between two samples, seconds.
    pub sample_period_secs: f64,
    /// What produced the file, for example `copre sim record 0.1.0 --seed 7` or a driver name.
    pub producer: String,
    /// Free key/values (seed, trial, scene...). Keys must not be one of the reserved keys
    /// `format_version`, `robot`, `joint_names`, `sample_period_secs`, `producer`.
    pub extra: BTreeMap<String, String>,
}

impl RecordingMeta {
    /// Checks what the writer relies on.
    ///
    /// # Errors
    /// A message naming the problem: no joints, a repeated or empty joint name, a period that
    /// is not a positive finite number, or an `extra` key that is reserved.
    pub(crate) fn validate(&self) -> Result<(), String> {
        if self.joint_names.is_empty() {
            return Err("the recording metadata names no joints".into());
        }
        for (i, name) in self.joint_names.iter().enumerate() {
            if name.is_empty() {
                return Err(format!("joint name {i} is empty"));
            }
            if self.joint_names[..i].contains(name) {
                return Err(format!("joint name `{name}` appears twice"));
            }
        }
        if !(self.sample_period_secs.is_finite() && self.sample_period_secs > 0.0) {
            return Err(format!(
                "sample_period_secs = {} is not a positive number of seconds",
                self.sample_period_secs
            ));
        }
        if let Some(k) = self
            .extra
            .keys()
            .find(|k| RESERVED_KEYS.contains(&k.as_str()))
        {
            return Err(format!(
                "extra metadata key `{k}` is reserved; choose another name"
            ));
        }
        Ok(())
    }

    /// The key/values of the `copre` metadata record.
    pub(crate) fn to_metadata(&self) -> BTreeMap<String, String> {
        let mut m = self.extra.clone();
        m.insert(KEY_FORMAT_VERSION.into(), FORMAT_VERSION.into());
        m.insert(KEY_ROBOT.into(), self.robot.clone());
        // A Vec<String> always serialises; the fallback is never taken.
        m.insert(
            KEY_JOINT_NAMES.into(),
            serde_json::to_string(&self.joint_names).unwrap_or_default(),
        );
        // `{}` of an f64 prints the shortest text that parses back to the same value.
        m.insert(
            KEY_SAMPLE_PERIOD.into(),
            format!("{}", self.sample_period_secs),
        );
        m.insert(KEY_PRODUCER.into(), self.producer.clone());
        m
    }

    /// Reads the `copre` metadata record back.
    ///
    /// # Errors
    /// A message naming the missing or malformed key, or an unknown `format_version`.
    pub(crate) fn from_metadata(m: &BTreeMap<String, String>) -> Result<Self, String> {
        let get = |k: &str| {
            m.get(k)
                .ok_or_else(|| format!("the `copre` metadata record has no `{k}` entry"))
        };
        let version = get(KEY_FORMAT_VERSION)?;
        if version != FORMAT_VERSION {
            return Err(format!(
                "the recording has format_version {version}; this copre reads version \
                 {FORMAT_VERSION}"
            ));
        }
        let names = get(KEY_JOINT_NAMES)?;
        let joint_names: Vec<String> = serde_json::from_str(names).map_err(|e| {
            format!("metadata `joint_names` = `{names}` is not a JSON array of strings: {e}")
        })?;
        let period = get(KEY_SAMPLE_PERIOD)?;
        let sample_period_secs: f64 = period
            .parse()
            .map_err(|_| format!("metadata `sample_period_secs` = `{period}` is not a number"))?;
        let meta = Self {
            robot: get(KEY_ROBOT)?.clone(),
            joint_names,
            sample_period_secs,
            producer: get(KEY_PRODUCER)?.clone(),
            extra: m
                .iter()
                .filter(|(k, _)| !RESERVED_KEYS.contains(&k.as_str()))
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect(),
        };
        meta.validate().map_err(|e| format!("metadata: {e}"))?;
        Ok(meta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta() -> RecordingMeta {
        RecordingMeta {
            robot: "arx_l5".into(),
            joint_names: (1..=6).map(|i| format!("joint{i}")).collect(),
            sample_period_secs: 0.032,
            producer: "unit test".into(),
            extra: BTreeMap::from([("seed".into(), "7".into())]),
        }
    }

    #[test]
    fn round_trips_through_the_key_values() {
        let m = meta();
        let kv = m.to_metadata();
        assert_eq!(
            kv["joint_names"],
            r#"["joint1","joint2","joint3","joint4","joint5","joint6"]"#
        );
        assert_eq!(kv["sample_period_secs"], "0.032");
        assert_eq!(RecordingMeta::from_metadata(&kv).unwrap(), m);
        let odd = RecordingMeta {
            sample_period_secs: 1.0 / 3.0,
            ..meta()
        };
        assert_eq!(
            RecordingMeta::from_metadata(&odd.to_metadata()).unwrap(),
            odd
        );
    }

    #[test]
    fn refuses_missing_and_malformed_entries() {
        for key in RESERVED_KEYS {
            let mut kv = meta().to_metadata();
            kv.remove(key);
            let e = RecordingMeta::from_metadata(&kv).unwrap_err();
            assert!(e.contains(key), "{e}");
        }
        let mut kv = meta().to_metadata();
        kv.insert("joint_names".into(), "joint1,joint2".into());
        assert!(
            RecordingMeta::from_metadata(&kv)
                .unwrap_err()
                .contains("JSON")
        );
        let mut kv = meta().to_metadata();
        kv.insert("sample_period_secs".into(), "-1".into());
        assert!(
            RecordingMeta::from_metadata(&kv)
                .unwrap_err()
                .contains("positive")
        );
        let mut kv = meta().to_metadata();
        kv.insert("format_version".into(), "2".into());
        assert!(
            RecordingMeta::from_metadata(&kv)
                .unwrap_err()
                .contains("format_version 2")
        );
    }

    #[test]
    fn validation_names_the_problem() {
        let mut m = meta();
        m.joint_names[3] = "joint1".into();
        assert!(m.validate().unwrap_err().contains("twice"));
        let mut m = meta();
        m.extra.insert("robot".into(), "x".into());
        assert!(m.validate().unwrap_err().contains("reserved"));
        assert!(
            RecordingMeta {
                joint_names: vec![],
                ..meta()
            }
            .validate()
            .is_err()
        );
    }
}

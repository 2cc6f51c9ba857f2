//! Shards: one run's instances split into N contiguous parts, one per task of a batch system's
//! array job (a Slurm job array, a Kubernetes Indexed Job), balanced by estimated work (steps
//! at the largest step weighted by the model's step cost), decided from the scenario alone
//! without choosing any step; and the content hash
//! that tells `merge` the shards belong together.
//!
//! Contiguous ranges keep the run order: the shards' tables, concatenated in shard order, are
//! the unsharded table row for row (each row is a function of its instance alone).

use super::simulate::{Job, PLAN_CHUNK};
use crate::engine::batch::InstanceSpec;
use crate::engine::plan::relative_step_cost;
use crate::error::Error;
use crate::model::coeffs::metrics_window;
use std::ops::Range;

/// Task `index` of `count` (0 ≤ index < count).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// The most shards a run may be split into.
pub const MAX_SHARDS: usize = 100_000;

impl Shard {
    /// `--shard K/N` (0 ≤ K < N), or `auto` / `auto/N`: K (and N) from the batch system's
    /// environment, read through `env`: a Slurm array task (K = (SLURM_ARRAY_TASK_ID −
    /// SLURM_ARRAY_TASK_MIN) / SLURM_ARRAY_TASK_STEP, N = SLURM_ARRAY_TASK_COUNT, else
    /// MAX − MIN + 1) or a Kubernetes
    /// Indexed Job (K = JOB_COMPLETION_INDEX, N given as `auto/N`).
    pub fn parse(spec: &str, env: &dyn Fn(&str) -> Option<String>) -> Result<Shard, Error> {
        let bad = |why: String| {
            Error::input(format!(
                "--shard {spec:?}: {why}; expected K/N with 0 ≤ K < N ≤ {MAX_SHARDS} (e.g. 0/4), auto (a Slurm array task) or auto/N (a Kubernetes Indexed Job)"
            ))
        };
        let number = |text: &str, what: &str| -> Result<usize, Error> {
            text.trim().parse::<usize>().map_err(|_| {
                let digits =
                    !text.trim().is_empty() && text.trim().bytes().all(|b| b.is_ascii_digit());
                bad(if digits {
                    format!("{what} {text:?} is too large")
                } else {
                    format!("{what} {text:?} is not a whole number")
                })
            })
        };
        let (k, n) = match spec.split_once('/') {
            None if spec.trim() == "auto" => from_env(None, env).map_err(bad)?,
            None => return Err(bad("no /".into())),
            Some((k, n)) => {
                let n = number(n, "N")?;
                if k.trim() == "auto" {
                    from_env(Some(n), env).map_err(bad)?
                } else {
                    (number(k, "K")?, n)
                }
            }
        };
        if !(1..=MAX_SHARDS).contains(&n) {
            return Err(bad(format!("N = {n} is out of range")));
        }
        if k >= n {
            return Err(bad(format!(
                "K = {k} is not below N = {n} (shards are numbered from 0)"
            )));
        }
        Ok(Shard { index: k, count: n })
    }

    /// This shard's instances of a run whose instances weigh `work` (see [`instance_work`]).
    pub fn range(&self, work: &[f64]) -> Range<usize> {
        partition(work, self.count)[self.index].clone()
    }
}

/// K and N from the batch system's environment; N, if given, must agree.
fn from_env(
    n_given: Option<usize>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<(usize, usize), String> {
    let var = |name: &str| -> Result<Option<usize>, String> {
        match env(name) {
            None => Ok(None),
            Some(v) => v.trim().parse::<usize>().map(Some).map_err(|_| {
                if !v.trim().is_empty() && v.trim().bytes().all(|b| b.is_ascii_digit()) {
                    format!("{name} = {v:?} is too large")
                } else {
                    format!("{name} = {v:?} is not a whole number")
                }
            }),
        }
    };
    let slurm = var("SLURM_ARRAY_TASK_ID")?;
    let index = var("JOB_COMPLETION_INDEX")?;
    let any_slurm = [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_MAX",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_STEP",
    ]
    .iter()
    .any(|v| env(v).is_some());
    if any_slurm && index.is_some() {
        return Err(
            "both SLURM_ARRAY_TASK_* variables (a Slurm array task) and JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) are set, so which task this is is ambiguous; give --shard K/N".into(),
        );
    }
    if let Some(id) = slurm {
        let min = var("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        // A stepped array (--array=0-6:2) numbers its tasks MIN, MIN + STEP, …
        let step = var("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
        if step == 0 {
            return Err(
                "SLURM_ARRAY_TASK_STEP = 0 is not a step; Slurm sets it to 1 or more".into(),
            );
        }
        let max = var("SLURM_ARRAY_TASK_MAX")?;
        if let Some(max) = max {
            if max < min {
                return Err(format!(
                    "SLURM_ARRAY_TASK_MAX = {max} is below SLURM_ARRAY_TASK_MIN = {min}"
                ));
            }
            if id > max {
                return Err(format!(
                    "SLURM_ARRAY_TASK_ID = {id} is above SLURM_ARRAY_TASK_MAX = {max}"
                ));
            }
        }
        let from_range = max.map(|max| ((max - min) / step).saturating_add(1));
        let count = match (var("SLURM_ARRAY_TASK_COUNT")?, from_range) {
            (Some(c), Some(r)) if c != r => {
                return Err(format!(
                    "SLURM_ARRAY_TASK_COUNT = {c} but MIN {min} … MAX {} in steps of {step} make {r} tasks",
                    max.unwrap_or(0)
                ))
            }
            (Some(c), _) => c,
            (None, Some(r)) => r,
            (None, None) => {
                return Err(
                    "SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_COUNT nor SLURM_ARRAY_TASK_MAX is".into(),
                )
            }
        };
        if id < min {
            return Err(format!(
                "SLURM_ARRAY_TASK_ID = {id} is below SLURM_ARRAY_TASK_MIN = {min}"
            ));
        }
        if (id - min) % step != 0 {
            return Err(format!(
                "SLURM_ARRAY_TASK_ID = {id} is not SLURM_ARRAY_TASK_MIN = {min} plus a multiple of SLURM_ARRAY_TASK_STEP = {step}"
            ));
        }
        let k = (id - min) / step;
        if count == 0 {
            return Err("SLURM_ARRAY_TASK_COUNT = 0: an array has at least one task".into());
        }
        if k >= count {
            return Err(format!(
                "SLURM_ARRAY_TASK_ID = {id} is task {k} (MIN {min}, STEP {step}), past the array's {count} tasks (IDs below {}); a stepped array (--array=0-6:2) also needs SLURM_ARRAY_TASK_STEP, which Slurm sets",
                min.saturating_add(count.saturating_mul(step))
            ));
        }
        if let Some(n) = n_given {
            if n != count {
                return Err(format!("N = {n} but the Slurm array has {count} tasks"));
            }
        }
        return Ok((k, count));
    }
    if let Some(k) = index {
        return match n_given {
            Some(n) => Ok((k, n)),
            None => Err(
                "JOB_COMPLETION_INDEX is set (a Kubernetes Indexed Job) but the number of shards is not: give --shard auto/N with N = the Job's completions".into(),
            ),
        };
    }
    Err("neither SLURM_ARRAY_TASK_ID (a Slurm array task) nor JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set".into())
}

/// `count` contiguous ranges covering `0..work.len()` in order, each holding as near a
/// `count`-th of the total work as whole instances allow: range j ends at the first instance
/// where the running total reaches (j + 1)/count of the whole. Some ranges are empty where
/// there are fewer instances than shards.
pub fn partition(work: &[f64], count: usize) -> Vec<Range<usize>> {
    let total: f64 = work.iter().sum();
    let mut out = Vec::with_capacity(count);
    let mut start = 0;
    let mut running = 0.0;
    let mut i = 0;
    for j in 0..count {
        let target = total * (j + 1) as f64 / count as f64;
        if j + 1 == count {
            i = work.len();
        } else {
            // Take instances while the running total stays nearer the target with them.
            while i < work.len() && running + 0.5 * work[i] <= target {
                running += work[i];
                i += 1;
            }
        }
        out.push(start..i);
        start = i;
    }
    out
}

/// One instance's estimated work, from the instance alone (no step is chosen for it): its
/// steps to the end of its window at the largest step it may take (the fixed step, else
/// [`DT_MAX`]) times its model's relative step cost, with the digest of its key
/// ([`InstanceSpec::computed_key`] without the step, which under `auto` is a function of the
/// instance): an instance whose key an earlier one of the run had weighs nothing, since the
/// engine computes equal instances once (a baseline that does not read the swept parameters is
/// one instance, not one per point). Under `auto` a stiff instance takes more steps than this
/// says: the estimate only balances shards, it never changes a row.
///
/// [`DT_MAX`]: crate::engine::stability::DT_MAX
pub fn instance_work(s: &InstanceSpec, timing: &crate::engine::batch::Timing) -> (u128, f64) {
    let (_, k_end) = metrics_window(
        s.modes,
        &s.params,
        largest_step(timing),
        timing.settle_time,
        timing.duration,
    );
    (
        key_digest(&s.computed_key(0.0)),
        k_end as f64 * relative_step_cost(s.modes),
    )
}

/// The digests of the computed keys seen so far in a run ([`key_digest`]): already
/// well-mixed numbers, so the set takes their low word as its hash.
pub type SeenKeys = std::collections::HashSet<u128, std::hash::BuildHasherDefault<DigestHasher>>;

/// The hasher of [`SeenKeys`]: the low 64 bits of a digest.
#[derive(Default)]
pub struct DigestHasher(u64);

impl std::hash::Hasher for DigestHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = self.0.rotate_left(8) ^ b as u64;
        }
    }
    fn write_u128(&mut self, v: u128) {
        self.0 = v as u64;
    }
}

/// The largest step an instance of `timing` may take: the fixed one, else [`DT_MAX`].
fn largest_step(timing: &crate::engine::batch::Timing) -> f64 {
    match timing.step {
        crate::engine::batch::StepChoice::Fixed(dt) => dt,
        crate::engine::batch::StepChoice::Auto => crate::engine::stability::DT_MAX,
    }
}

/// A 128-bit digest of a computed key: what a run's shard balance remembers of each instance
/// (16 bytes, where the key is some seventy words). Two keys share a digest with odds near
/// 2⁻¹²⁸ per pair, and then only the balance of the shards is affected, never a row.
pub fn key_digest(key: &[u64]) -> u128 {
    let half = |salt: u64| {
        let mut h = ContentHash(0xcbf2_9ce4_8422_2325 ^ salt);
        for &w in key {
            h.word(w);
        }
        h.0 as u128
    };
    half(0) << 64 | half(0x9e37_79b9_7f4a_7c15)
}

/// A run's content hash, fed in order one 64-bit word at a time: FNV-1a's multiply on the
/// whole word, then the high half folded into the low (so that every bit reaches every
/// other), a multiply and a shift per word where byte-wise FNV took eight (hashing every
/// instance of a million-instance run is then a fraction of a second).
pub struct ContentHash(u64);

impl ContentHash {
    /// Starts with the tool's version: another version may compute other digits.
    pub fn new() -> ContentHash {
        let mut h = ContentHash(0xcbf2_9ce4_8422_2325);
        h.bytes(env!("CARGO_PKG_VERSION").as_bytes());
        h
    }
    pub fn word(&mut self, w: u64) {
        self.0 = (self.0 ^ w).wrapping_mul(0x0000_0100_0000_01b3);
        self.0 ^= self.0 >> 29;
    }
    /// Bytes, eight to a word (the last one zero-padded); their count first, so that no two
    /// sequences of byte strings feed the same words.
    pub fn bytes(&mut self, b: &[u8]) {
        self.word(b.len() as u64);
        for chunk in b.chunks(8) {
            let mut w = [0u8; 8];
            w[..chunk.len()].copy_from_slice(chunk);
            self.word(u64::from_le_bytes(w));
        }
    }
    pub fn f64(&mut self, v: f64) {
        self.word(v.to_bits());
    }
    /// A string (its length first, see [`ContentHash::bytes`]).
    pub fn str(&mut self, s: &str) {
        self.bytes(s.as_bytes());
    }
    /// An instance's own hash ([`ContentHash::instance`] from a fresh start), a word for a
    /// run's hash to take in its place.
    pub fn of_instance(s: &InstanceSpec) -> u64 {
        let mut h = ContentHash(0xcbf2_9ce4_8422_2325);
        h.instance(s);
        h.0
    }
    /// An instance as it is run: case, modes ([`crate::model::Modes::words`]) and every
    /// parameter. Its step is not fed: it is the run's fixed step, or under `auto` a function
    /// of the instance alone (and of this version), which [`ContentHash::timing`] records.
    pub fn instance(&mut self, s: &InstanceSpec) {
        self.str(&s.case);
        for w in s.modes.words() {
            self.word(w);
        }
        for v in s.params.0 {
            self.f64(v);
        }
    }
    /// The window and how the step is chosen (`auto`, or the fixed step).
    pub fn timing(&mut self, t: &crate::engine::batch::Timing) {
        self.f64(t.duration);
        self.f64(t.settle_time);
        match t.step {
            crate::engine::batch::StepChoice::Auto => self.word(0),
            crate::engine::batch::StepChoice::Fixed(dt) => {
                self.word(1);
                self.f64(dt);
            }
        }
    }
    /// The hash as 16 hexadecimal digits.
    pub fn finish(&self) -> String {
        format!("{:016x}", self.0)
    }
}

impl Default for ContentHash {
    fn default() -> Self {
        ContentHash::new()
    }
}

/// The run's estimated work per instance ([`instance_work`]) and its content hash: the
/// tool's version, the table's header, the timing and every instance (case, modes, every
/// parameter; each instance's own hash, [`ContentHash::instance`], fed in run order), so shards
/// of the same resolved scenario (whatever its file is called) carry the same hash and any
/// change to what is computed changes it. No step is chosen: every shard makes this pass over
/// the whole run, its instances made and weighed on every core, and plans only its own part.
pub fn work_and_hash(job: &Job) -> Result<(Vec<f64>, String), Error> {
    // An instance's own hash, its key's digest and its estimated work.
    type Weighed = (u64, u128, f64);
    use rayon::prelude::*;
    const PIECE: usize = 1024;
    let mut h = ContentHash::new();
    h.bytes(job.columns.header().join(",").as_bytes());
    h.timing(&job.timing);
    let n = job.instances.len();
    let mut work = Vec::with_capacity(n);
    let mut seen = SeenKeys::default();
    for start in (0..n).step_by(PLAN_CHUNK) {
        let end = (start + PLAN_CHUNK).min(n);
        let pieces: Vec<Range<usize>> = (start..end)
            .step_by(PIECE)
            .map(|s| s..(s + PIECE).min(end))
            .collect();
        let weighed: Vec<Result<Vec<Weighed>, Error>> = pieces
            .into_par_iter()
            .map(|r| {
                Ok(job
                    .instances
                    .instances(r)?
                    .iter()
                    .map(|s| {
                        let (key, w) = instance_work(s, &job.timing);
                        (ContentHash::of_instance(s), key, w)
                    })
                    .collect())
            })
            .collect();
        // In run order: the first error is the first bad instance's.
        for piece in weighed {
            for (instance, key, w) in piece? {
                h.word(instance);
                work.push(if seen.insert(key) { w } else { 0.0 });
            }
        }
    }
    Ok((work, h.finish()))
}

/// Where a shard sits in its run, for the metadata and `merge`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShardRecord {
    pub shard: Shard,
    /// Its instances in the whole run's numbering.
    pub range: Range<usize>,
    /// Instances of the whole run.
    pub total: usize,
}

/// A job's instances `range` of another source, renumbered from 0.
pub struct ShardSource {
    pub inner: Box<dyn super::simulate::InstanceSource>,
    pub range: Range<usize>,
}

impl super::simulate::InstanceSource for ShardSource {
    fn len(&self) -> usize {
        self.range.len()
    }
    fn instances(&self, r: Range<usize>) -> Result<Vec<InstanceSpec>, Error> {
        self.inner
            .instances(self.range.start + r.start..self.range.start + r.end)
    }
    fn held_bytes(&self) -> u64 {
        self.inner.held_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env_of(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let vars: Vec<(String, String)> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| vars.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone())
    }

    #[test]
    fn shards_parse_from_the_flag_and_the_batch_systems() {
        let none = env_of(&[]);
        assert_eq!(
            Shard::parse("2/4", &none).unwrap(),
            Shard { index: 2, count: 4 }
        );
        for bad in ["4/4", "a/4", "1/0", "3", "-1/4", "auto", "1/100001"] {
            let e = Shard::parse(bad, &none).unwrap_err();
            assert!(e.message.contains("--shard"), "{bad}: {}", e.message);
        }
        let slurm = env_of(&[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "4"),
        ]);
        assert_eq!(
            Shard::parse("auto", &slurm).unwrap(),
            Shard { index: 2, count: 4 }
        );
        let counted = env_of(&[
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
        ]);
        assert_eq!(
            Shard::parse("auto", &counted).unwrap(),
            Shard { index: 0, count: 8 }
        );
        let stepped = env_of(&[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "6"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ]);
        assert_eq!(
            Shard::parse("auto", &stepped).unwrap(),
            Shard { index: 2, count: 4 }
        );
        let unstepped = env_of(&[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        let e = Shard::parse("auto", &unstepped).unwrap_err();
        assert!(e.message.contains("SLURM_ARRAY_TASK_STEP"), "{}", e.message);
        let e = Shard::parse("auto/5", &slurm).unwrap_err();
        assert!(
            e.message.contains("the Slurm array has 4 tasks"),
            "{}",
            e.message
        );
        let k8s = env_of(&[("JOB_COMPLETION_INDEX", "3")]);
        assert_eq!(
            Shard::parse("auto/4", &k8s).unwrap(),
            Shard { index: 3, count: 4 }
        );
        let both = env_of(&[
            ("JOB_COMPLETION_INDEX", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]);
        let e = Shard::parse("auto/5", &both).unwrap_err();
        assert!(e.message.contains("ambiguous"), "{}", e.message);
        let e = Shard::parse("auto", &k8s).unwrap_err();
        assert!(e.message.contains("give --shard auto/N"), "{}", e.message);
        // A step of 0, an array of no tasks and a number past u64 are named for what they are.
        let zero_step = env_of(&[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "7"),
            ("SLURM_ARRAY_TASK_STEP", "0"),
        ]);
        let e = Shard::parse("auto", &zero_step).unwrap_err();
        assert!(
            e.message.contains("SLURM_ARRAY_TASK_STEP = 0"),
            "{}",
            e.message
        );
        let no_tasks = env_of(&[
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "0"),
        ]);
        let e = Shard::parse("auto", &no_tasks).unwrap_err();
        assert!(
            e.message.contains("SLURM_ARRAY_TASK_COUNT = 0"),
            "{}",
            e.message
        );
        let past = env_of(&[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]);
        let e = Shard::parse("auto", &past).unwrap_err();
        assert!(e.message.contains("IDs below 3"), "{}", e.message);
        let e = Shard::parse("0/18446744073709551616", &none).unwrap_err();
        assert!(e.message.contains("is too large"), "{}", e.message);
        let e = Shard::parse("auto/2", &k8s).unwrap_err();
        assert!(
            e.message.contains("K = 3 is not below N = 2"),
            "{}",
            e.message
        );
    }

    #[test]
    fn a_partition_covers_in_order_and_balances_the_work() {
        // Work between 1 and 10 from a small LCG (any spread will do).
        let mut state = 7u64;
        let mut draw = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            1.0 + 9.0 * ((state >> 11) as f64 / (1u64 << 53) as f64)
        };
        for count in [1, 2, 3, 4, 7, 16] {
            for n in [0, 1, 3, 10, 100] {
                let work: Vec<f64> = (0..n).map(|_| draw()).collect();
                let parts = partition(&work, count);
                assert_eq!(parts.len(), count);
                let mut next = 0;
                for p in &parts {
                    assert_eq!(p.start, next);
                    next = p.end;
                }
                assert_eq!(next, n);
                // Each part's work is within the largest instance of an equal share.
                let total: f64 = work.iter().sum();
                let largest = work.iter().copied().fold(0.0, f64::max);
                for p in &parts {
                    let w: f64 = work[p.clone()].iter().sum();
                    assert!(
                        (w - total / count as f64).abs() <= largest + 1e-9,
                        "{count} shards of {n}: {w} against {}",
                        total / count as f64
                    );
                }
            }
        }
        // Heavy instances first: the split follows the work, not the count.
        let parts = partition(&[10.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0], 2);
        assert_eq!(parts, vec![0..1, 1..10]);
    }
}

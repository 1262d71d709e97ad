//! Whatever a configuration file says, `glide train --config` starts or
//! exits with a message naming the field: never a panic (exit code 101), an
//! abort or an overflow. Random files are built from a small valid one with
//! one to four fields set to edge values (zero, negative, huge, NaN,
//! infinities, wrong types, unknown names).

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use proptest::prelude::*;

const GLIDE: &str = env!("CARGO_BIN_EXE_glide");

/// A run that is still going after this has started: it is killed and passes.
const STARTED_AFTER: Duration = Duration::from_secs(5);

const BASE: &str = r#"
name = "fuzz"
total_steps = 256
threads = 1
[scenario]
uavs = 2
mines = 2
targets = 2
[ppo]
num_envs = 2
num_steps = 64
minibatch_size = 32
update_epochs = 1
hidden = [16]
"#;

const INTEGER_FIELDS: &[&str] = &[
    "total_steps",
    "seed",
    "threads",
    "checkpoint_every",
    "scenario.uavs",
    "scenario.mines",
    "scenario.targets",
    "scenario.broadcast_period_steps",
    "scenario.max_steps",
    "ppo.num_envs",
    "ppo.num_steps",
    "ppo.minibatch_size",
    "ppo.update_epochs",
];
const FLOAT_FIELDS: &[&str] = &[
    "ppo.learning_rate",
    "ppo.adam_eps",
    "ppo.gamma",
    "ppo.gae_lambda",
    "ppo.clip_coef",
    "ppo.ent_coef",
    "ppo.vf_coef",
    "ppo.max_grad_norm",
    "ppo.init_log_std",
    "ppo.max_log_std",
];
const OTHER_FIELDS: &[(&str, &[&str])] = &[
    (
        "architecture",
        &[
            r#""cglide""#,
            r#""dglide""#,
            r#""dglide-shared""#,
            r#""joint""#,
        ],
    ),
    ("engine", &[r#""fused""#, r#""burn""#, r#""gpu""#]),
    (
        "scenario.preset",
        &[r#""paper""#, r#""reference""#, r#""moon""#],
    ),
    (
        "scenario.fidelity",
        &[r#""reference""#, r#""corrected""#, "3"],
    ),
    (
        "ppo.hidden",
        &[
            "[]",
            "[0]",
            "[1]",
            "[513]",
            "[8, 8, 8, 8, 8]",
            "[-1]",
            "[1e3]",
        ],
    ),
    ("ppo.anneal_lr", &["true", "false", "1"]),
    ("ppo.ratio", &[r#""joint""#, r#""per_uav""#, r#""each""#]),
    ("ppo.unknown_knob", &["1"]),
    (
        "name",
        &[r#""""#, r#""../up""#, r#"".hidden""#, r#""ok-name""#, "7"],
    ),
];
const INTEGERS: &[&str] = &[
    "0",
    "1",
    "3",
    "33",
    "4096",
    "4097",
    "-1",
    "4294967296",
    "4503599627370496",
    "9223372036854775807",
    "-9223372036854775808",
    "1.5",
    r#""7""#,
];
const FLOATS: &[&str] = &[
    "nan", "inf", "-inf", "0.0", "-0.0", "1e300", "-1e300", "1e-300", "0.5", "2.0", "3.5e38",
    "-25.0", "1", r#""x""#,
];

/// One field set to one literal.
fn mutation() -> impl Strategy<Value = (String, String)> {
    let int = (
        prop::sample::select(INTEGER_FIELDS),
        prop::sample::select(INTEGERS),
    );
    let float = (
        prop::sample::select(FLOAT_FIELDS),
        prop::sample::select(FLOATS),
    );
    let other = prop::sample::select(OTHER_FIELDS)
        .prop_flat_map(|(f, vs)| (Just(f), prop::sample::select(vs)));
    prop_oneof![int, float, other].prop_map(|(f, v)| (f.to_owned(), v.to_owned()))
}

/// BASE with the mutations applied, as TOML text.
fn config_text(mutations: &[(String, String)]) -> String {
    let mut doc: toml::Table = BASE.parse().unwrap();
    for (path, literal) in mutations {
        let value: toml::Table = format!("v = {literal}").parse().unwrap();
        let value = value["v"].clone();
        match path.split_once('.') {
            Some((table, key)) => {
                let t = doc
                    .entry(table)
                    .or_insert_with(|| toml::Table::new().into());
                t.as_table_mut().unwrap().insert(key.into(), value);
            }
            None => {
                doc.insert(path.clone(), value);
            }
        }
    }
    toml::to_string(&doc).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn a_config_starts_or_names_the_field(mutations in prop::collection::vec(mutation(), 1..=4)) {
        let dir = std::env::temp_dir().join(format!("glide-badcfg-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let text = config_text(&mutations);
        let path = dir.join("fuzz.toml");
        std::fs::write(&path, &text).unwrap();
        let mut child = Command::new(GLIDE)
            .args(["train", "--quiet", "--max-updates", "1", "--config"])
            .arg(&path)
            .arg("--runs-dir")
            .arg(dir.join("runs"))
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break Some(status);
            }
            if start.elapsed() > STARTED_AFTER {
                let _ = child.kill();
                child.wait().unwrap();
                break None; // still training: it started
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let mut stderr = String::new();
        child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        let Some(status) = status else { return Ok(()) };
        match status.code() {
            Some(0) => {}
            Some(1) => {
                let named = mutations.iter().any(|(path, _)| {
                    stderr.contains(path.rsplit('.').next().unwrap())
                });
                prop_assert!(named, "the message names no field set in\n{text}\n{stderr}");
            }
            other => prop_assert!(false, "exit {other:?} on\n{text}\n{stderr}"),
        }
    }
}

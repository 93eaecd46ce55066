//! The contact keywords (the command line's `--tangential` ... `--rolling-friction`, Python's
//! `drop(tangential=...)`) have one mapping onto a scenario and onto contact options: written
//! into a scenario they read back as the `[physics]` keys a file with the same values has, the
//! options that scenario gives are the keywords' options over the paper's law, and a keyword
//! left out keeps what the scenario had.

use grainfall::contact::ContactOptions;
use grainfall::io::scenario::{ContactKeywords, Scenario};

fn keywords() -> ContactKeywords {
    ContactKeywords {
        tangential: Some("mindlin_rescale/force".into()),
        tangential_damping: Some("tsuji".into()),
        tangential_restitution: Some(0.5),
        rolling: Some("sds".into()),
        k_roll: Some(2.5e3),
        gamma_roll: Some(0.1),
        rolling_friction: Some(0.05),
        ..Default::default()
    }
}

#[test]
fn keywords_over_a_scenario_read_as_the_same_keys_in_a_file() {
    let mut sc = Scenario::default();
    sc.physics.damping = "tsuji".into();
    sc.physics.beta = 0.3;
    sc.set_contact_keywords(&keywords());
    let file = r#"
[physics]
damping = "tsuji"
beta = 0.3
tangential = "mindlin_rescale/force"
tangential_damping = "tsuji"
tangential_restitution = 0.5
rolling = "sds"
k_roll = 2.5e3
gamma_roll = 0.1
[material]
rolling_friction = 0.05
"#;
    let read = Scenario::from_str_named(file, "keys.toml").unwrap();
    assert_eq!(sc, read);
    sc.validate().unwrap();
    let from_scenario = sc.contact_options().unwrap();
    let from_keywords = keywords().options(ContactOptions::default()).unwrap();
    assert_eq!(from_scenario, from_keywords);
}

#[test]
fn a_keyword_left_out_keeps_the_scenario_s_value() {
    let mut sc = Scenario::default();
    sc.physics.tangential_damping = "x_gammat".into();
    sc.physics.x_gammat = 0.5;
    let before = sc.clone();
    sc.set_contact_keywords(&ContactKeywords::default());
    assert_eq!(sc, before);
    // A dashpot parameter alone keeps the base's dashpot and rolling model.
    let base = before.contact_options().unwrap();
    let only_x = ContactKeywords {
        x_gammat: Some(2.0),
        ..Default::default()
    };
    let o = only_x.options(base).unwrap();
    assert_eq!(o.tangential_damping.name(), "x_gammat");
    assert_eq!(o.rolling, base.rolling);
    let bad = ContactKeywords {
        rolling: Some("sticky".into()),
        ..Default::default()
    };
    let e = bad.options(base).unwrap_err().to_string();
    assert!(e.contains("sticky"), "{e}");
}

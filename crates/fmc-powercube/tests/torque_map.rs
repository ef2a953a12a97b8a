//! Current–torque map files: the format (errors name the file, line and key), and a
//! chain opened with maps by address whose effort commands the simulated modules
//! measure as the map's currents.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::path::Path;
use std::time::Duration;

use fmc_devices::{Arm, JointCommand, JointCommands};
use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus};
use fmc_powercube::codec::ModuleId;
use fmc_powercube::sim::SimArm;
use fmc_powercube::{
    ChainConfig, CurrentTorqueMap, CurrentTorqueMapFile, ModuleTorqueMap, PowerCubeChain,
    PowerCubeError,
};

fn id(n: u8) -> ModuleId {
    ModuleId::new(n).unwrap()
}

fn parse(text: &str) -> Result<CurrentTorqueMapFile, String> {
    CurrentTorqueMapFile::from_toml(text, Path::new("m.toml")).map_err(|e| e.to_string())
}

#[test]
fn the_file_round_trips_and_bad_values_name_line_and_key() {
    let f = CurrentTorqueMapFile {
        module_id: Some(3),
        serial: Some(90001),
        firmware: Some(0x4638),
        gear_ratio: Some(100.0),
        dead_band_a: 0.55,
        slope_nm_per_a: 4.0,
        r2: Some(0.99),
        source: Some("a \"quoted\" source".into()),
    };
    let text = f.to_toml();
    assert!(text.contains("dead_band_A = 0.55\n") && text.contains("slope_Nm_per_A = 4.0\n"));
    assert_eq!(parse(&text).unwrap(), f);
    let minimal = parse("dead_band_A = 0\nslope_Nm_per_A = 2\n").unwrap();
    assert_eq!(
        minimal.map(),
        CurrentTorqueMap {
            dead_band: 0.0,
            torque_per_amp: 2.0
        }
    );
    let e = parse("dead_band_A = 0.5\nslope_Nm_per_A = -4.0\n").unwrap_err();
    assert!(e.starts_with("m.toml:2: slope_Nm_per_A: -4"), "{e}");
    let e = parse("# c\ndead_band_A = nan\nslope_Nm_per_A = 4.0\n").unwrap_err();
    assert!(e.starts_with("m.toml:2: dead_band_A:"), "{e}");
    let e = parse("module_id = 40\ndead_band_A = 0.5\nslope_Nm_per_A = 4.0\n").unwrap_err();
    assert!(e.starts_with("m.toml:1: module_id: 40"), "{e}");
    let e = parse("dead_band_A = 0.5\nslope_Nm_per_A = 4.0\ntorque_per_amp = 4.0\n").unwrap_err();
    assert!(
        e.starts_with("m.toml:3:") && e.contains("torque_per_amp"),
        "{e}"
    );
    let e = parse("dead_band_A = 0.5\n").unwrap_err();
    assert!(e.contains("slope_Nm_per_A"), "{e}");
    let e = parse("dead_band_A = 0.5\nslope_Nm_per_A = 4.0\nr2 = 1.5\n").unwrap_err();
    assert!(e.starts_with("m.toml:3: r2:"), "{e}");
    let e = CurrentTorqueMapFile::load(Path::new("/nonexistent/map.toml")).unwrap_err();
    assert!(e.to_string().starts_with("/nonexistent/map.toml: "), "{e}");
}

fn mapped(file: CurrentTorqueMapFile, at: u8) -> ModuleTorqueMap {
    ModuleTorqueMap {
        id: id(at),
        file,
        path: format!("maps/{at}.toml").into(),
    }
}

#[test]
fn a_chain_with_maps_by_address_sends_the_maps_currents() {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let sim = SimArm::first_n(&bus, 3).unwrap();
    let serial = sim.with_module(id(2), |s| s.serial_number()).unwrap();
    let map = CurrentTorqueMapFile {
        module_id: Some(2),
        serial: Some(serial),
        firmware: None,
        gear_ratio: None,
        dead_band_a: 0.6,
        slope_nm_per_a: 5.0,
        r2: None,
        source: None,
    };
    let mut chain = PowerCubeChain::discover_with_maps(
        bus.node(),
        ChainConfig::default(),
        &[mapped(map.clone(), 2)],
    )
    .unwrap();
    chain.home_all(Duration::from_secs(60)).unwrap();
    let mut cmd = JointCommands::new(3);
    for k in 0..3 {
        cmd.set(k, JointCommand::effort(2.0).unwrap()).unwrap();
    }
    chain.write(&cmd).unwrap();
    chain.link_mut().sleep(Duration::from_millis(100)).unwrap();
    // Module 2 on the map: 0.6 + 2 / 5 = 1.0 A; module 1 on parameter 0x07, no dead band.
    let i2 = sim.with_module(id(2), |s| s.current()).unwrap();
    assert!((i2 - 1.0).abs() < 0.01, "{i2}");
    let k1 = sim
        .with_module(id(1), |s| s.spec().torque_per_amp())
        .unwrap();
    let i1 = sim.with_module(id(1), |s| s.current()).unwrap();
    assert!((i1 - 2.0 / k1).abs() < 0.01, "{i1} vs {}", 2.0 / k1);
    drop(chain);

    // A map for an absent address, two for one, or one measured on another module.
    let open = |maps: &[ModuleTorqueMap]| {
        PowerCubeChain::discover_with_maps(bus.node(), ChainConfig::default(), maps)
            .map(|_| ())
            .unwrap_err()
    };
    let e = open(&[mapped(map.clone(), 9)]);
    assert!(
        matches!(&e, PowerCubeError::TorqueMap { module, .. } if module.get() == 9),
        "{e}"
    );
    assert!(e.to_string().contains("maps/9.toml"), "{e}");
    let e = open(&[mapped(map.clone(), 2), mapped(map.clone(), 2)]);
    assert!(e.to_string().contains("second map"), "{e}");
    let e = open(&[mapped(map.clone(), 3)]);
    assert!(e.to_string().contains(&format!("serial {serial}")), "{e}");
    // Modules 1 and 2 are both PR 110, and each has its own serial number: module 1's
    // map is refused at address 2.
    let serial1 = sim.with_module(id(1), |s| s.serial_number()).unwrap();
    assert_ne!(serial1, serial);
    let mut one = map;
    one.serial = Some(serial1);
    let e = open(&[mapped(one, 2)]);
    assert!(e.to_string().contains(&format!("serial {serial1}")), "{e}");
}

#[test]
fn the_simulated_arms_maps_in_fixtures_match_its_module_files() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/modules/maps");
    let specs = fmc_powercube::ModuleSpec::thesis_arm().unwrap();
    for (k, spec) in specs.iter().enumerate() {
        let n = u8::try_from(k + 1).unwrap();
        let m = ModuleTorqueMap::load(id(n), &dir.join(format!("{n}.toml"))).unwrap();
        assert_eq!(m.file.module_id, Some(n));
        // The simulated module at address n answers the file's serial plus n - 1.
        assert_eq!(m.file.serial, Some(spec.serial_number + u32::from(n) - 1));
        let (db, k_true) = (spec.dead_band, spec.torque_per_amp());
        assert!(
            (m.file.dead_band_a - db).abs() / db < 0.05,
            "{n}: {:?}",
            m.file
        );
        assert!(
            (m.file.slope_nm_per_a - k_true).abs() / k_true < 0.05,
            "{n}: {:?}",
            m.file
        );
    }
}

#[test]
fn a_map_file_of_an_earlier_version_still_loads() {
    let old = "# Current-torque map (SI: A, N*m/A)\nmodule = \"PR 090\"\ndead_band = 0.55\n\
               torque_per_amp = 4.0\nr2 = 0.995\nsource = \"fmc ident current-torque\"\n";
    let m = parse(old).unwrap();
    assert_eq!(
        (m.dead_band_a, m.slope_nm_per_a, m.r2),
        (0.55, 4.0, Some(0.995))
    );
    assert_eq!(
        m.source.as_deref(),
        Some("fmc ident current-torque (module PR 090)")
    );
    assert_eq!((m.module_id, m.serial), (None, None));
    // Written back, it is in today's keys.
    let again = parse(&m.to_toml()).unwrap();
    assert_eq!(again, m);
    assert!(m.to_toml().contains("dead_band_A = 0.55"));
}

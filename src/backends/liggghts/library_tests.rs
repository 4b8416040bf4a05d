//! Tests of the in-process side's setup commands and messages.
use super::*;

#[test]
fn setup_drops_the_run_and_adds_coupling_fixes() {
    let script =
        "# c\natom_style granular\n\nneighbor 2e-4 bin\nfix integr all nve/sphere\nrun 400\n";
    assert_eq!(
        setup_commands(script, false, 1000),
        vec![
            "atom_style granular",
            "neighbor 2e-4 bin",
            "fix integr all nve/sphere"
        ]
    );
    let coupled = setup_commands(script, true, 1);
    assert_eq!(coupled.len(), 5);
    assert_eq!(coupled[1], "neighbor 2e-4 nsq");
    assert!(coupled[3].contains("couple/cfd couple_every 0 mpi"));
    assert!(coupled[4].ends_with("couple/cfd/force/implicit"));
}

#[test]
fn not_loaded_error_says_how_to_install() {
    let msg = LibraryError::NotLoaded {
        reason: "libliggghts.so.3: cannot open shared object file".into(),
    }
    .to_string();
    assert!(msg.contains("LIGGGHTS is not installed"), "{msg}");
    assert!(
        msg.contains("sudo bash scripts/install-external.sh --liggghts-only"),
        "{msg}"
    );
}

//! Unit tests of a group's insertion through `groups::insert_particles`: rows read from a
//! file, lattice and random placement. Beside the rooms they test, so that those rooms do not
//! lean on groups.rs (which uses them).

mod file {
    use crate::particles::insert::groups::insert_particles;
    use crate::particles::insert::test_scenes::*;

    #[test]
    fn file_rows_become_particles() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("p.csv"),
            "# a comment\n diameter , x, y, z, vz, vy, vx\n0.01, 0.05, 0.05, 0.05, 1, 2, 3\n\n0.02,0.02,0.02,0.02,0,0,0\n",
        )
        .unwrap();
        let s = scene_at(
            dir.path(),
            "[[particles]]\nmaterial = \"glass\"\nfile = \"p.csv\"\nangular_velocity = [0.0, 0.0, 5.0]\n\
             [[particles]]\nmaterial = \"steel\"\ncount = 20\ndiameter = 0.005\nvelocity = [0.0, 0.0, -1.0]\n",
        );
        let p = insert_particles(&s).unwrap();
        assert_eq!(p.len(), 22);
        assert_eq!(p.position[0], [0.05, 0.05, 0.05]);
        assert_eq!(p.radius[..2], [0.005, 0.01]);
        assert_eq!(p.velocity[0], [3.0, 2.0, 1.0]);
        assert_eq!(p.angular_velocity[1], [0.0, 0.0, 5.0]);
        assert_eq!(p.velocity[2], [0.0, 0.0, -1.0]);
        assert_no_overlap(&p);
    }

    /// What the hand-split reader skipped the csv reader skips too, and line numbers stay
    /// those of the file: CRLF ends, blank and whitespace-only lines, comments after
    /// leading blanks.
    #[test]
    fn file_lines_as_written() {
        let dir = tempfile::tempdir().unwrap();
        let s = scene_at(
            dir.path(),
            "[[particles]]\nmaterial = \"glass\"\nfile = \"p.csv\"\n",
        );
        let text = "# c\r\n\r\n  x , y,z,diameter\r\n   \r\n  # c, 2\r\n0.05,0.05,0.05,0.01\r\n0.05,0.05,x,0.01\r\n";
        std::fs::write(dir.path().join("p.csv"), text).unwrap();
        let e = insert_particles(&s).unwrap_err().to_string();
        assert!(
            e.contains("line 7: `x` in column 3 is not a finite number"),
            "{e}"
        );
        let good = &text[..text.rfind("0.05,0.05,x").unwrap()];
        std::fs::write(dir.path().join("p.csv"), good).unwrap();
        let p = insert_particles(&s).unwrap();
        assert_eq!(p.position, vec![[0.05, 0.05, 0.05]]);
    }

    #[test]
    fn file_errors_name_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let s = scene_at(
            dir.path(),
            "[[particles]]\nmaterial = \"glass\"\nfile = \"p.csv\"\n",
        );
        let cases = [
            ("x,y,z\n", "line 1: the header has no column `diameter`"),
            ("x,y,z,diam\n", "line 1: unknown column `diam`"),
            ("0.1,0.1,0.1,0.01\n", "line 1: `0.1` is a number, but the first line must be a header"),
            ("x,y,z,diameter,vx\n", "give all three of vx, vy, vz"),
            ("x,y,z,diameter\n# c\n0.05,0.05,abc,0.01\n", "line 3: `abc` in column 3 is not a finite number"),
            ("x,y,z,diameter\n0.05,0.05,0.05\n", "line 2: expected 4 comma-separated values"),
            ("x,y,z,diameter\n0.05,0.05,0.05,0\n", "line 2: diameter 0 must be > 0"),
            ("x,y,z,diameter\n0.05,0.05,0.099,0.01\n", "line 2: the particle at [0.05, 0.05, 0.099]"),
            ("x,y,z,diameter\n0.05,0.05,0.05,0.01\n0.05,0.05,0.058,0.01\n", "line 3: the particle at [0.05, 0.05, 0.058] overlaps the particle on line 2 by 2.000e-3 m"),
            ("x,y,z,diameter\n", "no particle rows"),
        ];
        for (text, fragment) in cases {
            std::fs::write(dir.path().join("p.csv"), text).unwrap();
            let e = message(insert_particles(&s).unwrap_err());
            assert!(e.contains(fragment), "{text:?}: {e}");
            assert!(e.contains("particles.0.file") && e.contains("p.csv"), "{e}");
        }
        std::fs::remove_file(dir.path().join("p.csv")).unwrap();
        let e = message(insert_particles(&s).unwrap_err());
        assert!(e.contains("cannot read it"), "{e}");
    }
}

mod placement {
    use crate::particles::insert::groups::insert_particles;
    use crate::particles::insert::placement::LATTICE_GAP_FACTOR;
    use crate::particles::insert::test_scenes::*;
    use crate::particles::InitialParticles;
    use crate::scene::{ParticleGroup, Region};

    #[test]
    fn lattice_fills_x_first_and_counts_sites() {
        let s = scene(
            "[[particles]]\nmaterial = \"steel\"\ncount = 12\ndiameter = 0.01\nplacement = \"lattice\"\n\
             region = { min = [0.0, 0.0, 0.0], max = [0.03, 0.02, 0.1] }\n",
        );
        let p = insert_particles(&s).unwrap();
        assert_eq!(p.len(), 12);
        let spacing = 0.01 * LATTICE_GAP_FACTOR;
        assert_eq!(p.position[0], [0.005, 0.005, 0.005]);
        assert!((p.position[1][0] - (0.005 + spacing)).abs() < 1e-15);
        assert_eq!(p.position[1][1], 0.005);
        assert_no_overlap(&p);
        assert!(
            p.material.iter().all(|&m| m == 1),
            "steel is the second material"
        );

        // 0.03 m fits 2 sites on x (3 would need 0.030002 m), 0.02 m fits 1 on y, 0.1 m fits 9 on z.
        let too_many = s.particles[0].clone();
        let mut s2 = s.clone();
        s2.particles[0] = ParticleGroup {
            count: 19,
            ..too_many
        };
        let e = message(insert_particles(&s2).unwrap_err());
        assert!(e.contains("holds only 18 lattice sites (2 x 1 x 9"), "{e}");
        assert!(e.contains("particles.0.count"), "{e}");
    }

    #[test]
    fn random_placement_is_inside_and_clear() {
        let s = scene(
            "[[particles]]\nmaterial = \"glass\"\ncount = 400\ndiameter = 0.004\n\
             region = { min = [0.0, 0.0, 0.05], max = [0.1, 0.1, 0.1] }\n\
             [[particles]]\nmaterial = \"steel\"\ncount = 300\n\
             diameter = { distribution = \"uniform\", min = 0.002, max = 0.006 }\n",
        );
        let p = insert_particles(&s).unwrap();
        assert_eq!(p.len(), 700);
        assert_no_overlap(&p);
        let first = InitialParticles {
            position: p.position[..400].to_vec(),
            radius: p.radius[..400].to_vec(),
            ..Default::default()
        };
        assert_inside(&first, s.particles[0].region.unwrap());
        assert_inside(
            &p,
            Region {
                min: s.domain.min,
                max: s.domain.max,
            },
        );
        assert_eq!(p.velocity.len(), 700);
        assert_eq!(p.angular_velocity.len(), 700);
        assert_eq!(&p.material[..400], &[0; 400][..]);
        assert_eq!(&p.material[400..], &[1; 300][..]);
    }

    #[test]
    fn random_placement_is_reproducible() {
        let group = |seed: u64| {
            format!("[[particles]]\nmaterial = \"glass\"\ncount = 50\ndiameter = 0.005\nseed = {seed}\n")
        };
        let a = insert_particles(&scene(&group(7))).unwrap();
        let b = insert_particles(&scene(&group(7))).unwrap();
        let c = insert_particles(&scene(&group(8))).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.position, c.position);
    }

    #[test]
    fn too_dense_random_placement_is_refused() {
        // 0.1^3 m^3 region; 4000 spheres of 6 mm take 0.452 of it.
        let s = scene("[[particles]]\nmaterial = \"glass\"\ncount = 4000\ndiameter = 0.006\n");
        let e = message(insert_particles(&s).unwrap_err());
        assert!(
            e.contains("particles.0.count") && e.contains("= 4000"),
            "{e}"
        );
        assert!(
            e.contains("solid fraction of 0.452") && e.contains("limit 0.35"),
            "{e}"
        );
    }
}

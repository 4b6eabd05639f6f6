//! Unit tests of the reader on small inline files.

use super::*;

const V41: &str = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$PhysicalNames\n2\n2 1 \"a\"\n2 2 \"b c\"\n$EndPhysicalNames\n\
$Entities\n0 0 1 0\n7 0 0 0 1 1 0 2 1 -2 0\n$EndEntities\n\
$Nodes\n1 4 1 40\n2 7 0 4\n10\n20\n30\n40\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n$EndNodes\n\
$Elements\n1 2 1 2\n2 7 2 2\n1 10 20 30\n2 10 30 40\n$EndElements\n";

fn read(s: &str) -> Result<Mesh, MeshError> {
    read_msh_bytes(s.as_bytes(), "t.msh", ReadOptions::default())
}

#[test]
fn entity_in_two_groups_gives_one_record_per_group() {
    let m = read(V41).unwrap();
    let t = m.block(ElementKind::Tri3).unwrap();
    assert_eq!(t.len(), 4);
    assert_eq!(t.physical, vec![1, 2, 1, 2]);
    assert_eq!(m.groups.len(), 2);
    assert_eq!(m.groups[1].name.as_deref(), Some("b c"), "names may hold spaces");
    assert_eq!(m.node_tags, vec![10, 20, 30, 40], "sparse tags map to dense indices");
    let s = m.group_summaries();
    assert!((s[0].measure - 1.0).abs() < 1e-15 && (s[1].measure - 1.0).abs() < 1e-15);
}

#[test]
fn crlf_line_ends_read_the_same() {
    let a = read(V41).unwrap();
    let b = read(&V41.replace('\n', "\r\n")).unwrap();
    assert_eq!(a, b);
}

#[test]
fn unknown_sections_are_skipped_and_lines_still_counted() {
    // three comment lines before $Nodes move element 2 from line 29 to line 32
    let s = V41.replace("$Nodes\n", "$Comments\nanything $Nodes here\n$EndComments\n$Nodes\n");
    assert!(read(&s).is_ok());
    let broken = s.replace("10 30 40", "10 30 41");
    let e = read(&broken).unwrap_err();
    assert_eq!(e.to_string(), "t.msh:32: element 2 refers to node 41, which $Nodes does not define");
}

#[test]
fn elements_without_physical_group_have_tag_zero_and_no_region() {
    let s = V41.replace("7 0 0 0 1 1 0 2 1 -2 0", "7 0 0 0 1 1 0 0 0").replace("2\n2 1 \"a\"\n2 2 \"b c\"\n", "0\n");
    let m = read(&s).unwrap();
    assert_eq!(m.block(ElementKind::Tri3).unwrap().physical, vec![0, 0]);
    assert!(m.groups.is_empty());
}

#[test]
fn quads_are_read() {
    let s = V41.replace("1 2 1 2\n2 7 2 2\n1 10 20 30\n2 10 30 40\n", "1 1 1 1\n2 7 3 1\n1 10 20 30 40\n");
    let m = read(&s).unwrap();
    assert_eq!(m.block(ElementKind::Quad4).unwrap().len(), 2);
    assert!(m.triangles().unwrap_err().contains("quadrangles"));
    assert!((m.group_summaries()[0].measure - 1.0).abs() < 1e-15);
}

#[test]
fn huge_counts_are_rejected_before_allocating() {
    let s = V41.replace("$Nodes\n1 4 1 40", "$Nodes\n1 99999999999999 1 40");
    let e = read(&s).unwrap_err();
    assert!(e.to_string().contains("no larger than the file"), "{e}");
}

const V22: &str = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n2\n1 2 \"edge\"\n2 1 \"domain\"\n$EndPhysicalNames\n\
$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 1 1 0\n4 0 1 0\n$EndNodes\n\
$Elements\n3\n1 1 2 2 1 1 2\n2 2 2 1 1 1 2 3\n3 2 2 1 1 1 3 4\n$EndElements\n";

/// `base` with line `n` (from 1) replaced by `text`.
fn with_line(base: &str, n: usize, text: &str) -> String {
    let mut lines: Vec<&str> = base.lines().collect();
    lines[n - 1] = text;
    lines.join("\n") + "\n"
}

/// Each edit of one line is an error on `line` whose message holds `says`.
fn assert_rejected(base: &str, cases: &[(usize, &str, usize, &str)]) {
    assert!(read(base).is_ok());
    for &(n, text, line, says) in cases {
        let e = read(&with_line(base, n, text)).expect_err(text);
        assert_eq!((e.at, e.to_string().contains(says)), (Location::Line(line), true), "line {n} as '{text}': {e}");
    }
}

#[test]
fn a_line_with_a_field_too_many_or_too_few_is_an_error_on_that_line_in_2_2() {
    assert_rejected(
        V22,
        &[
            (
                19,
                "2 2 2 1 1 1 2 3 4",
                19,
                "element line has 9 fields, expected 8: tag, type, number of tags, 2 tags, the 3 nodes of a tri3",
            ),
            (19, "2 2 2 1 1 1 2", 19, "element line has 7 fields, expected 8"),
            (18, "1 1 2 2 1 1 2 3", 18, "element line has 8 fields, expected 7"),
            (18, "1 1 2 2 1 1", 18, "element line has 6 fields, expected 7"),
            (19, "2 2", 19, "element line has 2 fields, expected at least 3"),
            (19, "2 2 99999 1 1 1 2 3", 19, "expected 100005"),
            (12, "2 1 0 0 0", 12, "node line has 5 fields, expected 4: node tag, x, y, z"),
            (12, "2 1 0", 12, "node line has 3 fields, expected 4"),
            (7, "2 1 \"domain\" x", 7, "physical name line has 4 fields, expected 3"),
            (7, "2 \"domain\"", 7, "physical name line has 2 fields, expected 3"),
            (7, "2 1 domain", 7, "a double-quoted name"),
            (7, "2 1 \"domain", 7, "a closing quote on the same line"),
            (2, "2.2 0", 2, "$MeshFormat line has 2 fields, expected 3"),
            (2, "2.2 0 8 1", 2, "$MeshFormat line has 4 fields, expected 3"),
            (10, "4 4", 10, "number of nodes has 2 fields, expected 1"),
            (17, "", 17, "number of elements has 0 fields, expected 1"),
            (9, "$Nodes x", 9, "a section header such as $Nodes, alone on its line"),
            (15, "$EndNodes $EndNodes", 15, "missing $EndNodes: found '$EndNodes $EndNodes'"),
            (16, "", 16, "found 'an empty line'"),
        ],
    );
}

#[test]
fn a_count_that_does_not_match_its_lines_is_an_error_where_they_part() {
    assert_rejected(
        V22,
        &[
            (10, "5", 15, "expected node 5 of the 5 that line 10 announces, found '$EndNodes'"),
            (10, "3", 14, "nodes beyond the 3 that line 10 announces: found '4 0 1 0' where $EndNodes belongs"),
            (17, "4", 21, "expected element 4 of the 4 that line 17 announces, found '$EndElements'"),
            (5, "1", 7, "physical names beyond the 1 that line 5 announces"),
        ],
    );
    assert_rejected(
        V41,
        &[
            (15, "2 7 0 5", 15, "a block of 5 nodes, after 0 in the blocks before it, exceeds the 4 that line 14 announces"),
            (15, "2 7 0 3", 19, "node coordinate line has 1 fields, expected 3"),
            (27, "2 7 2 3", 27, "a block of 3 elements, after 0 in the blocks before it, exceeds the 2 that line 26 announces"),
            (
                27,
                "2 7 2 1",
                29,
                "element blocks beyond the 1 that line 26 announces: found '2 10 30 40' where $EndElements belongs",
            ),
            (26, "2 2 1 2", 30, "expected element block 2 of the 2 that line 26 announces"),
            (26, "1 3 1 3", 26, "$Elements header says 3 elements, its blocks hold 2"),
            (14, "1 5 1 40", 14, "$Nodes header says 5 nodes, its blocks hold 4"),
        ],
    );
}

#[test]
fn a_line_with_a_field_too_many_or_too_few_is_an_error_on_that_line_in_4_1() {
    assert_rejected(
        V41,
        &[
            (28, "1 10 20 30 40", 28, "element line has 5 fields, expected 4: tag and the 3 nodes of a tri3"),
            (28, "1 10 20", 28, "element line has 3 fields, expected 4"),
            (21, "1 0 0 0", 21, "node coordinate line has 4 fields, expected 3: x, y, z"),
            (21, "1 0", 21, "node coordinate line has 2 fields, expected 3"),
            (17, "20 30", 17, "node tag line has 2 fields, expected 1"),
            (15, "2 7 0 4 0", 15, "node block header has 5 fields, expected 4"),
            (15, "2 7 0", 15, "node block header has 3 fields, expected 4"),
            (27, "2 7 2 2 2", 27, "element block header has 5 fields, expected 4"),
            (26, "1 2 1 2 2", 26, "$Elements header has 5 fields, expected 4"),
            (14, "1 4 1", 14, "$Nodes header has 3 fields, expected 4"),
            (11, "7 0 0 0 1 1 0 2 1 -2", 11, "entity line has 10 fields, expected at least 11"),
            (11, "7 0 0 0 1 1 0 2 1 -2 0 5", 11, "entity line has 12 fields, expected 11"),
            (11, "7 0 0 0 1 1 0", 11, "entity line has 7 fields, expected at least 8"),
            (10, "0 0 1", 10, "$Entities header has 3 fields, expected 4"),
            (6, "2 1 \"a\" \"a\"", 6, "physical name line has 4 fields, expected 3"),
            (7, "2 2 \"b c", 7, "a closing quote on the same line"),
        ],
    );
}

#[test]
fn trailing_blanks_and_crlf_are_accepted_and_nothing_else_changes() {
    for base in [V22, V41] {
        let a = read(base).unwrap();
        let spaced: String = base.lines().map(|l| format!("{l} \t \r\n")).collect();
        assert_eq!(read(&spaced).unwrap(), a);
        let tabs: String =
            base.lines().map(|l| if l.contains('"') { format!("{l}\n") } else { l.replace(' ', "\t") + "\n" }).collect();
        assert_eq!(read(&tabs).unwrap(), a);
        assert_eq!(read(&format!("{base}\n\n  \n")).unwrap(), a, "blank lines after the last section");
    }
}

#[test]
fn a_line_that_reads_as_another_valid_layout_is_still_an_error_on_that_line() {
    assert_rejected(
        V22,
        &[
            // tag dropped: "2 2 1 1 1 2 3" is a tri3 with the one tag 1
            (19, "2 2 1 1 1 2 3", 19, "element tag count 1, expected at least 2 (physical, elementary)"),
            (19, "2 2 0 1 2 3", 19, "element tag count 0"),
            (
                19,
                "2 2 3 1 1 2 1 2 3",
                19,
                "element tag count 3: the third tag counts the partition tags after it, so it is 0, not 2",
            ),
            // tag doubled: "3 3 2 2 1 1 1 3 4" is a quad4 on nodes 1 1 3 4
            (20, "3 3 2 2 1 1 1 3 4", 20, "element 3 lists node 1 twice"),
        ],
    );
    assert!(read(&with_line(V22, 19, "2 2 4 1 1 1 5 1 2 3")).is_ok(), "a partitioned element: 1 partition, number 5");
    assert_rejected(
        V41,
        &[
            (
                11,
                "7 0 0 0 1 1 0 2 1 -2 3 1 2 3",
                11,
                "surface 7 is bounded by curve 1, which $Entities does not define before it",
            ),
            (29, "2 10 30 30", 29, "element 2 lists node 30 twice"),
        ],
    );
    let curves = V41.replace("0 0 1 0\n7", "2 1 1 0\n1 0 0 0 0\n2 1 0 0 0\n5 0 0 0 1 0 0 0 3 1 -2 1\n7");
    assert_eq!(curves.lines().nth(9), Some("2 1 1 0"));
    let e = read(&curves).unwrap_err();
    assert_eq!(e.to_string(), "t.msh:13: curve 5 has 3 bounding points; a curve has 2 at most");
    let twice = V41.replace("0 0 1 0\n7 0 0 0 1 1 0 2 1 -2 0", "0 0 2 0\n7 0 0 0 1 1 0 2 1 -2 0\n7 0 0 0 1 1 0 0 0");
    assert_eq!(read(&twice).unwrap_err().to_string(), "t.msh:12: surface 7 is defined twice");
}

#[test]
fn what_a_well_formed_file_may_not_say_is_an_error_on_the_line_that_says_it() {
    assert_rejected(
        V22,
        &[
            (7, "1 2 \"domain\"", 7, "a second name for physical group (dimension 1, tag 2); line 6 names it \"edge\""),
            (20, "2 2 2 1 1 1 3 4", 20, "duplicate element tag 2"),
            (10, "0", 10, "$Nodes holds no node; a mesh has at least one"),
        ],
    );
    let twice = V22.replace("$EndElements\n", "$EndElements\n$Elements\n1\n4 1 2 2 1 3 4\n$EndElements\n");
    assert_eq!(read(&twice).unwrap_err().to_string(), "t.msh:22: a second $Elements section");
    assert_rejected(
        V41,
        &[
            (7, "2 1 \"b c\"", 7, "a second name for physical group (dimension 2, tag 1); line 6 names it \"a\""),
            (29, "1 10 30 40", 29, "duplicate element tag 1"),
            (14, "0 0 0 0", 14, "$Nodes holds no node"),
            (14, "1 4 40 10", 14, "$Nodes header: minimum tag 40 is above the maximum 10"),
            (14, "1 4 10 12", 14, "$Nodes header: 4 nodes cannot have distinct tags in [10, 12]"),
            (14, "1 4 10 30", 19, "node tag 40 lies outside [10, 30], the range that line 14 gives"),
            (14, "1 4 20 50", 16, "node tag 10 lies outside [20, 50]"),
            (26, "1 2 2 2", 26, "$Elements header: 2 elements cannot have distinct tags in [2, 2]"),
            (26, "1 2 2 5", 28, "element tag 1 lies outside [2, 5], the range that line 26 gives"),
            (27, "2 8 2 2", 27, "element block on surface 8, which $Entities does not define"),
        ],
    );
}

#[test]
fn elements_in_no_physical_group_are_kept_and_counted_for_a_warning() {
    // 2.2 with -save_all: the line is in no group
    let m = read(&with_line(V22, 18, "1 1 2 0 1 1 2").replace("2\n1 2 \"edge\"\n", "1\n")).unwrap();
    assert_eq!(m.untagged(), vec![(ElementKind::Line2, 1, 1)]);
    assert_eq!(m.untagged_warning().unwrap(), "1 of 1 line2 elements are in no physical group (tag 0); no region holds them");
    assert_eq!(read(V22).unwrap().untagged_warning(), None);
    // gmsh writes the range of no element as [SIZE_MAX, 0]
    let no_groups = V41.replace("7 0 0 0 1 1 0 2 1 -2 0", "7 0 0 0 1 1 0 0 0").replace("2\n2 1 \"a\"\n2 2 \"b c\"\n", "0\n");
    let empty = no_groups.replace("1 2 1 2\n2 7 2 2\n1 10 20 30\n2 10 30 40\n", "0 0 18446744073709551615 0\n");
    assert!(read(&empty).unwrap().blocks.is_empty());
}

//! The generated documentation: the committed results page of the smoke scenario is what
//! `pietra run` (through `pietra report`) writes for it, up to the section that records the
//! machine and the commit.

mod common;

use common::{reference, root};

/// A Markdown page's section from its heading to the next `## ` heading.
fn section<'a>(page: &'a str, heading: &str) -> &'a str {
    let start = page
        .find(heading)
        .unwrap_or_else(|| panic!("no section {heading:?}"));
    let s = &page[start..];
    &s[..s[3..].find("\n## ").map_or(s.len(), |i| i + 3)]
}

/// The page up to its provenance section (the only machine- and build-dependent part).
fn content(page: &str) -> &str {
    let end = page
        .find(pietra::report::results_page::PROVENANCE)
        .expect("a results page ends with its provenance section");
    &page[..end]
}

#[test]
fn the_committed_smoke_results_page_is_the_smoke_runs() {
    let made = std::fs::read_to_string(reference().join("results.md")).unwrap();
    let committed = std::fs::read_to_string(root().join("docs/results/smoke.md")).unwrap();
    assert!(
        content(&made) == content(&committed),
        "docs/results/smoke.md is not the smoke run's results.md: regenerate it with `pietra run --scenario scenarios/smoke.toml --out DIR` and copy DIR/results.md\n--- made ---\n{}",
        content(&made)
    );
    assert!(made.contains("## Table 1") && made.contains("## Navigation"));
}

/// The README's headline tables are the generated pages' rows, copied verbatim: every row of a
/// table in its "Headline results" section appears in `docs/results/quick.md`, `paper.md` or
/// `arena.md` (so a number there cannot drift from the run it came from).
#[test]
fn the_readmes_headline_rows_are_rows_of_the_generated_pages() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let section = section(&readme, "## Headline results");
    let pages: String = ["quick", "paper", "arena"]
        .iter()
        .map(|p| std::fs::read_to_string(root().join(format!("docs/results/{p}.md"))).unwrap())
        .collect();
    let page_rows: Vec<&str> = pages.lines().filter(|l| l.starts_with("| ")).collect();
    let rows: Vec<&str> = section
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| method"))
        .collect();
    assert!(rows.len() >= 6, "the headline tables have rows: {rows:?}");
    for r in rows {
        assert!(
            page_rows.contains(&r),
            "README headline row not in docs/results/quick.md, paper.md or arena.md: {r}"
        );
    }
    for p in ["quick", "paper", "arena"] {
        let page = std::fs::read_to_string(root().join(format!("docs/results/{p}.md"))).unwrap();
        assert!(page.contains("Written by `pietra report`"), "{p}");
        assert!(
            page.contains(pietra::report::results_page::PROVENANCE),
            "{p}"
        );
    }
}

/// The claims of a generated page: claim text -> verdict (the last cell of each row of its
/// "The paper's claims on this run" table).
fn page_claims(page: &str) -> Vec<(String, String)> {
    section(page, "## The paper's claims on this run")
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| claim |"))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split(" | ").collect();
            let claim = cells[0].trim().to_string();
            (claim, cells[cells.len() - 1].trim().to_string())
        })
        .collect()
}

/// `docs/claims.md`'s matrix is the generated pages' verdicts: every row's cell for quick,
/// paper and arena is that page's "holds" cell for the claim ("-" where the page has no such
/// row), and every claim of every page has a row.
#[test]
fn the_claims_matrix_is_the_generated_pages_verdicts() {
    let protocols = ["quick", "paper", "arena"];
    let pages: Vec<Vec<(String, String)>> = protocols
        .iter()
        .map(|p| {
            page_claims(
                &std::fs::read_to_string(root().join(format!("docs/results/{p}.md"))).unwrap(),
            )
        })
        .collect();
    let doc = std::fs::read_to_string(root().join("docs/claims.md")).unwrap();
    let header = "| claim | quick | paper | arena |";
    let start = doc.find(header).expect("docs/claims.md has the matrix");
    let rows: Vec<Vec<String>> = doc[start..]
        .lines()
        .skip(2)
        .take_while(|l| l.starts_with("| "))
        .map(|l| {
            l.trim_matches('|')
                .split(" | ")
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect();
    for r in &rows {
        assert_eq!(
            r.len(),
            4,
            "a matrix row has a claim and three verdicts: {r:?}"
        );
        for (i, p) in protocols.iter().enumerate() {
            let verdict = pages[i]
                .iter()
                .find(|(c, _)| *c == r[0])
                .map_or("-", |(_, v)| v.as_str());
            assert_eq!(r[i + 1], verdict, "docs/claims.md, {p}, claim {:?}", r[0]);
        }
    }
    for (i, p) in protocols.iter().enumerate() {
        assert!(pages[i].len() >= 9, "{p} checks the paper's nine claims");
        for (c, _) in &pages[i] {
            assert!(
                rows.iter().any(|r| r[0] == *c),
                "docs/claims.md lacks {p}'s claim {c:?}"
            );
        }
    }
}

/// Every page under docs/ (and docs/results/) is named in the README's documentation map.
#[test]
fn every_docs_page_is_linked_from_the_readme() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let mut named = 0;
    for e in std::fs::read_dir(root().join("docs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            let rel = format!("docs/{}", p.file_name().unwrap().to_string_lossy());
            assert!(readme.contains(&rel), "README does not link {rel}");
            named += 1;
        }
    }
    assert!(named >= 10, "docs/ has its topic pages");
    assert!(readme.contains("docs/results/"));
}

/// `learning/table1.md` and the results page's Table 1 show the same means (both rounded from
/// `table1.csv`'s four decimals), on the smoke run.
#[test]
fn the_learning_table_and_the_results_page_agree_digit_for_digit() {
    let page = std::fs::read_to_string(reference().join("results.md")).unwrap();
    let md = std::fs::read_to_string(reference().join("learning/table1.md")).unwrap();
    let mean = |cell: &str| cell.split(" +- ").next().unwrap().trim().to_string();
    let start = page.find("## Table 1").unwrap();
    let mut checked = 0;
    for l in page[start..]
        .lines()
        .skip(1)
        .take_while(|l| !l.starts_with("## "))
    {
        if !l.starts_with("| ") || l.starts_with("| method") {
            continue;
        }
        let c: Vec<&str> = l.trim_matches('|').split(" | ").collect();
        let row = md
            .lines()
            .find(|r| r.starts_with(&format!("| {} |", c[0].trim())))
            .unwrap_or_else(|| panic!("table1.md has no row {}", c[0]));
        let d: Vec<&str> = row.trim_matches('|').split(" | ").collect();
        for i in 1..=3 {
            assert_eq!(mean(c[i]), mean(d[i]), "{} column {i}", c[0]);
        }
        checked += 1;
    }
    assert!(checked >= 6, "Table 1 has its rows");
}

/// docs/results/verti_bench.md is a generated page with the success by Verti-Bench difficulty,
/// and every row of the success table in docs/verti_bench.md is one of its rows, verbatim.
#[test]
fn the_verti_bench_page_is_generated_and_quoted_verbatim() {
    let page = std::fs::read_to_string(root().join("docs/results/verti_bench.md")).unwrap();
    assert!(page.contains("Written by `pietra report`"));
    assert!(page.contains(pietra::report::results_page::PROVENANCE));
    let table = section(&page, "### Verti-Bench worlds by difficulty");
    let table = &table[..table[3..].find("\n#").map_or(table.len(), |i| i + 3)];
    let page_rows: Vec<&str> = table.lines().filter(|l| l.starts_with("| ")).collect();
    // 8 sources x 3 alphas, each over low, mid and all.
    assert_eq!(page_rows.len(), 1 + 8 * 3, "{table}");
    assert!(
        page_rows[0].ends_with("| low | mid | all |"),
        "{}",
        page_rows[0]
    );
    let doc = std::fs::read_to_string(root().join("docs/verti_bench.md")).unwrap();
    let quoted: Vec<&str> = section(&doc, "## Navigation on the worlds")
        .lines()
        .filter(|l| l.starts_with("| "))
        .collect();
    assert!(
        quoted.len() >= 4,
        "docs/verti_bench.md quotes the success table"
    );
    for r in quoted {
        assert!(
            page_rows.contains(&r),
            "not a row of the generated page: {r}"
        );
    }
}

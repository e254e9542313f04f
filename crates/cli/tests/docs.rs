//! The docs print the search spaces from the tables the searches sample, so they cannot drift.

#[test]
fn the_usage_page_shows_both_search_spaces_as_the_code_has_them() {
    let path = "../../docs/usage.md";
    let page = std::fs::read_to_string(path).unwrap();
    for (name, table) in [
        (
            "rl-zoo's PPO space",
            hpo::space::markdown(&ppo::search::RL_ZOO_SPACE),
        ),
        (
            "the baseline's space",
            hpo::space::markdown(&baseline::search::space()),
        ),
    ] {
        assert!(
            page.contains(&table),
            "docs/usage.md does not show {name} as the code has it; the table is:\n{table}"
        );
    }
}

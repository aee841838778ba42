"""Backfill's choice of commits and its test of "the same program": tokens without comments and layout."""

from sphere_tools import backfill


def test_comments_and_layout_do_not_change_the_tokens():
    a = "fn f<'a>(x: &'a str) -> char { let s = \"// not a comment\"; /* outer /* nested */ */ '\"' }"
    b = """/// Docs.
fn f<'a>(
    x: &'a str, // a remark
) -> char {
    let s = "// not a comment";
    '"'
}"""
    assert backfill.rust_tokens(a) == backfill.rust_tokens(b.replace("x: &'a str,", "x: &'a str"))
    # What the program computes does change them.
    assert backfill.rust_tokens(a) != backfill.rust_tokens(a.replace("not a comment", "not a comment!"))
    assert backfill.rust_tokens("let x = 1.0;") != backfill.rust_tokens("let x = 1.5;")
    raw = 'let r = r#"a " // b"#; let c = \'\\n\';'
    assert backfill.rust_tokens(raw) == ["let", "r", "=", 'r#"a " // b"#', ";", "let", "c", "=", "'\\n'", ";"]


def test_candidates_are_the_commits_that_touch_the_renderer():
    commits = backfill.candidates()
    assert commits and backfill.FIRST not in commits  # it touched only the tools
    docs_only = backfill.git("log", "-1", "--format=%H", "edf0691").strip()  # docs/mutants.md
    assert docs_only not in commits
    assert backfill.git("log", "-1", "--format=%H", "57393f3").strip() in commits  # the culling in src/
    # Oldest first: each commit's parent chain reaches the ones before it.
    first, last = commits[0], commits[-1]
    assert backfill.git("merge-base", "--is-ancestor", first, last) == ""


def test_a_comment_only_commit_has_the_key_of_its_predecessor():
    """1e985ac changed only a comment in exact.rs after 1446c6f: one program, so one build serves both."""
    a, b = (backfill.git("log", "-1", "--format=%H", c).strip() for c in ("1446c6f", "1e985ac"))
    assert backfill.source_key(a) == backfill.source_key(b)
    assert backfill.source_key(a) != backfill.source_key(backfill.git("log", "-1", "--format=%H", "57393f3").strip())

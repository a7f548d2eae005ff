"""Includes and files that try to hurt: devices, FIFOs, symlinks out of the folder, paths
that escape it, files that lie about their size, include trees (diamonds, cycles, chains).

Each gives a positioned DslError at the include's string, quickly; none is an internal
error, none hangs, and the text of a refused file never appears in the message.
"""

from __future__ import annotations

import os
import stat
import threading
from pathlib import Path

import pytest

import digfuzz
from digfuzz.cli import main
from digfuzz.dsl import limits, loader
from digfuzz.dsl.loader import load, load_unchecked  # load(path, include_root=...)
from digfuzz.errors import DslError, SemanticError

SECRET = "TOP-SECRET-LINE"
MAIN = """ruleset r
include "{path}"
input x in [0, 1] uses lv
output y in [0, 1] default 0 uses lv
block b {{
  rule 1: if x is L or x is S or x is M then y is M
}}
"""
LEVELS = "terms lv = uniform S M L\n"
posix_only = pytest.mark.skipif(os.name != "posix", reason="POSIX file types")


def finishes(fn, seconds: float = 20):
    """fn() run in a daemon thread: (returned, raised); the test fails if it hangs."""
    out: dict = {}

    def run():
        try:
            out["value"] = fn()
        except BaseException as err:  # noqa: BLE001 - handed to the test
            out["error"] = err

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(seconds)
    assert not worker.is_alive(), f"still running after {seconds} s"
    return out.get("value"), out.get("error")


def refused(main_file: Path, **kw) -> DslError:
    _, err = finishes(lambda: load(main_file, **kw))
    assert isinstance(err, DslError), err
    rendered = err.render()
    assert SECRET not in rendered and "root:" not in rendered
    return err


def write_main(folder: Path, include: str) -> Path:
    f = folder / "main.fz"
    f.write_text(MAIN.format(path=include), encoding="utf-8")
    return f


def at_the_string(err: DslError, include: str, line: int = 2) -> None:
    d = err.first
    assert (d.span.line, d.span.col, d.span.end_col) == (line, 9, 9 + len(include) + 2)
    assert d.span.file.endswith("main.fz")
    rendered = err.render()
    assert f'include "{include}"\n            ' + "^" * (len(include) + 2) in rendered


@pytest.fixture
def project(tmp_path) -> Path:
    """tmp/outside/secret.fz (never to be read) and tmp/project/, the folder loaded."""
    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "secret.fz").write_text(f"{SECRET}\n{LEVELS}", encoding="utf-8")
    (tmp_path / "project").mkdir()
    return tmp_path / "project"


# --- the boundary ----------------------------------------------------------------------


def test_a_path_up_and_out_of_the_folder_is_refused_unread(project):
    err = refused(write_main(project, "../outside/secret.fz"))
    assert err.first.code == "include-outside" and isinstance(err, SemanticError)
    at_the_string(err, "../outside/secret.fz")


def test_an_absolute_path_is_refused_even_inside_the_folder(project):
    (project / "levels.fz").write_text(LEVELS, encoding="utf-8")
    path = str(project / "levels.fz")
    err = refused(write_main(project, path))
    assert err.first.code == "include-outside" and "absolute" in err.first.message
    at_the_string(err, path)


@posix_only
def test_a_symlink_out_of_the_folder_is_refused(project):
    (project / "levels.fz").symlink_to(project.parent / "outside" / "secret.fz")
    err = refused(write_main(project, "levels.fz"))
    assert err.first.code == "include-outside"
    at_the_string(err, "levels.fz")


@posix_only
def test_a_symlinked_folder_out_of_the_tree_is_refused(project):
    (project / "lib").symlink_to(project.parent / "outside", target_is_directory=True)
    assert refused(write_main(project, "lib/secret.fz")).first.code == "include-outside"


@posix_only
def test_a_symlink_within_the_folder_is_followed(project):
    (project / "real").mkdir()
    (project / "real" / "levels.fz").write_text(LEVELS, encoding="utf-8")
    (project / "levels.fz").symlink_to(project / "real" / "levels.fz")
    assert [t.name for t in load(write_main(project, "levels.fz")).termsets] == ["lv"]


def test_a_library_may_include_upwards_while_it_stays_inside_the_folder(project):
    (project / "lib").mkdir()
    (project / "common.fz").write_text(LEVELS, encoding="utf-8")
    (project / "lib" / "levels.fz").write_text('include "../common.fz"\n', encoding="utf-8")
    assert [t.name for t in load(write_main(project, "lib/levels.fz")).termsets] == ["lv"]


def test_a_library_cannot_climb_out_of_the_top_files_folder(project):
    (project / "lib").mkdir()
    (project / "lib" / "levels.fz").write_text('include "../../outside/secret.fz"\n',
                                              encoding="utf-8")
    err = refused(write_main(project, "lib/levels.fz"))
    d = err.first
    assert d.code == "include-outside" and d.span.file.endswith("levels.fz")
    assert (d.span.line, d.span.col) == (1, 9)
    assert 'include "../../outside/secret.fz"\n            ^^^^' in err.render()


def test_include_root_widens_the_boundary_by_keyword(project):
    main_file = write_main(project, "../outside/secret.fz")
    (project.parent / "outside" / "secret.fz").write_text(LEVELS, encoding="utf-8")
    assert [t.name for t in load(main_file, include_root=project.parent).termsets] == ["lv"]
    err = refused(main_file, include_root=project / "nowhere")
    assert err.first.code == "include-outside" and "include root" in err.first.message


def test_the_public_load_takes_the_include_root_too(project):
    main_file = write_main(project, "../outside/secret.fz")
    (project.parent / "outside" / "secret.fz").write_text(LEVELS, encoding="utf-8")
    with pytest.raises(DslError) as info:
        digfuzz.load(main_file)
    assert info.value.first.code == "include-outside"
    assert [t.name for t in digfuzz.load(main_file, include_root=project.parent).termsets] == ["lv"]


# --- what is not a regular file ----------------------------------------------------------


@posix_only
def test_a_fifo_is_refused_without_blocking(project):
    os.mkfifo(project / "levels.fz")
    err = refused(write_main(project, "levels.fz"))
    assert err.first.code == "include-not-file" and "FIFO" in err.first.message
    at_the_string(err, "levels.fz")


@posix_only
def test_the_public_load_refuses_a_fifo_include_without_blocking(project):
    os.mkfifo(project / "levels.fz")
    _, err = finishes(lambda: digfuzz.load(write_main(project, "levels.fz")))
    assert isinstance(err, DslError) and err.first.code == "include-not-file"


@posix_only
def test_a_fifo_as_the_top_level_file_is_refused_without_blocking(project):
    os.mkfifo(project / "main.fz")
    _, err = finishes(lambda: digfuzz.load(project / "main.fz"))
    assert isinstance(err, DslError) and err.first.code == "not-a-file"
    assert "FIFO" in err.first.message


@posix_only
@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom", "/dev/null"])
def test_a_device_is_refused_unread_inside_the_boundary(project, device):
    if not os.path.exists(device):
        pytest.skip(f"no {device}")
    rel = os.path.relpath(device, project)  # ../../../dev/zero, with / as the include root
    err = refused(write_main(project, rel), include_root="/")
    assert err.first.code == "include-not-file" and "character device" in err.first.message
    at_the_string(err, rel)


@posix_only
def test_a_device_through_a_symlink_is_outside(project):
    (project / "levels.fz").symlink_to("/dev/zero")
    assert refused(write_main(project, "levels.fz")).first.code == "include-outside"


@posix_only
def test_a_socket_is_refused(project):
    import socket

    sock = socket.socket(socket.AF_UNIX)
    path = project / "s.fz"
    try:
        sock.bind(str(path))
    except OSError:  # a path too long for a socket
        pytest.skip("cannot bind a UNIX socket here")
    try:
        err = refused(write_main(project, "s.fz"))
        assert err.first.code == "include-not-file" and "socket" in err.first.message
    finally:
        sock.close()


def test_a_directory_is_refused(project):
    (project / "lib").mkdir()
    err = refused(write_main(project, "lib"))
    assert err.first.code == "include-not-file" and "directory" in err.first.message
    at_the_string(err, "lib")


def test_a_missing_file_is_at_the_string_with_its_line_shown(project):
    err = refused(write_main(project, "nope.fz"))
    assert err.first.code == "missing-file"
    at_the_string(err, "nope.fz")


@posix_only
def test_a_symlink_loop_is_a_positioned_error(project):
    (project / "a.fz").symlink_to(project / "b.fz")
    (project / "b.fz").symlink_to(project / "a.fz")
    err = refused(write_main(project, "a.fz"))
    assert err.first.code == "missing-file"
    at_the_string(err, "a.fz")


@pytest.mark.parametrize("include, code", [
    ("lv\\u0000.fz", "include-bad-path"),  # ValueError: embedded null byte, before
    ("\\ud800.fz", "include-bad-path"),  # a lone surrogate: no file name holds it
    ("", "include-bad-path"),
    ("x" * 300 + ".fz", "missing-file"),  # ENAMETOOLONG: a name over 255 bytes
    ("a/" * 3000 + "x.fz", "include-bad-path"),  # over the path-length limit: never resolved
])
def test_paths_no_file_can_have(project, include, code):
    err = refused(write_main(project, include))
    assert err.first.code == code
    assert err.first.span.line == 2 and err.first.span.col == 9


def test_control_characters_of_a_path_are_escaped_in_the_message(project):
    err = refused(write_main(project, "\\u001b[2Jx.fz"))
    assert "\x1b" not in err.render() and "\\u001b[2Jx.fz" in err.first.message


# --- sizes ---------------------------------------------------------------------------------


def test_an_oversized_include_is_refused_from_its_size_unread(project):
    with open(project / "levels.fz", "wb") as f:
        f.truncate(limits.MAX_FILE_BYTES + 1)  # sparse: nothing to read, were it read
    err = refused(write_main(project, "levels.fz"))
    assert err.first.code == "limit-size" and str(limits.MAX_FILE_BYTES) in err.first.message
    at_the_string(err, "levels.fz")


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="no procfs")
def test_a_file_that_says_it_is_empty_is_still_read_bounded(project, monkeypatch):
    # procfs files have st_size 0 and produce text when read: the stat cannot bound them,
    # the single read of limit + 1 bytes does
    assert os.stat("/proc/self/status").st_size == 0
    with open("/proc/self/status", "rb") as f:
        assert len(f.read()) > 600
    monkeypatch.setattr(limits, "MAX_FILE_BYTES", 600)  # main.fz is under it
    rel = os.path.relpath("/proc/self/status", project)
    err = refused(write_main(project, rel), include_root="/")
    assert err.first.code == "limit-size" and "600" in err.first.message
    at_the_string(err, rel)
    assert "Name:" not in err.render()


def test_the_includes_of_one_load_share_a_byte_budget(project, monkeypatch):
    monkeypatch.setattr(limits, "MAX_TOTAL_BYTES", 200)
    (project / "a.fz").write_text("# " + "a" * 150 + "\n" + LEVELS, encoding="utf-8")
    err = refused(write_main(project, "a.fz"))
    assert err.first.code == "limit-size" and "all included files" in err.first.message
    at_the_string(err, "a.fz")


def test_a_long_include_chain_hits_the_depth_limit_not_the_recursion_limit(project):
    depth = limits.MAX_INCLUDE_DEPTH + 5
    for k in range(depth):
        (project / f"l{k}.fz").write_text(f'include "l{k + 1}.fz"\n', encoding="utf-8")
    (project / f"l{depth}.fz").write_text(LEVELS, encoding="utf-8")
    err = refused(write_main(project, "l0.fz"))
    assert err.first.code == "limit-includes" and "deep" in err.first.message
    assert err.first.span.col == 9


def test_the_number_of_included_files_is_capped(project, monkeypatch):
    monkeypatch.setattr(limits, "MAX_INCLUDED_FILES", 3)
    (project / "many.fz").write_text("".join(f'include "t{k}.fz"\n' for k in range(5)),
                                     encoding="utf-8")
    for k in range(5):
        (project / f"t{k}.fz").write_text(f"terms t{k} = uniform A B\n", encoding="utf-8")
    err = refused(write_main(project, "many.fz"))
    assert err.first.code == "limit-includes" and err.first.span.line == 3


# --- include trees -------------------------------------------------------------------------


def diamond(project: Path) -> Path:
    """main -> a, b; a -> d; b -> d."""
    (project / "d.fz").write_text(LEVELS, encoding="utf-8")
    (project / "a.fz").write_text('include "d.fz"\nterms ta = uniform P Q\n', encoding="utf-8")
    (project / "sub").mkdir()
    (project / "sub" / "b.fz").write_text('include "../d.fz"\nterms tb = uniform P Q\n',
                                          encoding="utf-8")
    main_file = project / "main.fz"
    main_file.write_text(MAIN.replace('include "{path}"', 'include "a.fz"\ninclude "sub/b.fz"')
                         .format(), encoding="utf-8")
    return main_file


def test_a_diamond_includes_the_shared_file_once(project):
    ruleset, sources = load_unchecked(diamond(project))
    assert [t.name for t in ruleset.termsets] == ["lv", "ta", "tb"]
    assert sum(name.endswith("d.fz") for name in sources) == 1
    assert [t.name for t in load(project / "main.fz").termsets] == ["lv", "ta", "tb"]


@posix_only
def test_one_file_reached_by_two_names_is_included_once(project):
    (project / "d.fz").write_text(LEVELS, encoding="utf-8")
    (project / "alias.fz").symlink_to(project / "d.fz")
    os.link(project / "d.fz", project / "hard.fz")
    main_file = project / "main.fz"
    main_file.write_text(MAIN.replace('include "{path}"', 'include "d.fz"\ninclude "alias.fz"\n'
                                      'include "hard.fz"\ninclude "./d.fz"').format(),
                         encoding="utf-8")
    assert [t.name for t in load(main_file).termsets] == ["lv"]


def test_a_cycle_is_still_an_error(project):
    (project / "a.fz").write_text('include "b.fz"\n', encoding="utf-8")
    (project / "b.fz").write_text('include "./a.fz"\n', encoding="utf-8")
    err = refused(write_main(project, "a.fz"))
    d = err.first
    assert d.code == "include-cycle" and "main.fz -> a.fz -> b.fz -> a.fz" in d.message
    assert d.span.file.endswith("b.fz") and (d.span.line, d.span.col) == (1, 9)
    assert 'include "./a.fz"\n            ^^^^^^^^' in err.render()


def test_a_library_including_the_top_file_is_a_cycle(project):
    (project / "a.fz").write_text('include "main.fz"\n', encoding="utf-8")
    assert refused(write_main(project, "a.fz")).first.code == "include-cycle"


# --- errors inside included files show that file's line ----------------------------------


def test_a_semantic_error_in_a_library_shows_the_librarys_line(project):
    (project / "levels.fz").write_text("terms lv = uniform S M L\nterms bad {\n"
                                       "  a = triangle(0.8, 0.5, 1)\n}\n", encoding="utf-8")
    err = refused(write_main(project, "levels.fz"))
    d = err.first
    assert d.code == "degenerate-term" and d.span.file.endswith("levels.fz")
    assert "\n      a = triangle(0.8, 0.5, 1)\n      ^" in err.render()


def test_errors_in_two_files_each_show_their_own_line(project):
    (project / "levels.fz").write_text("terms lv = uniform S M L\nterms bad {\n"
                                       "  a = triangle(0.8, 0.5, 1)\n}\n", encoding="utf-8")
    main_file = write_main(project, "levels.fz")
    main_file.write_text(main_file.read_text(encoding="utf-8").replace("then y is M",
                                                                        "then y is Q"),
                         encoding="utf-8")
    err = refused(main_file)
    files = {Path(d.span.file).name for d in err.diagnostics}
    assert files == {"levels.fz", "main.fz"}
    rendered = err.render()
    assert "a = triangle(0.8, 0.5, 1)\n      ^" in rendered
    assert "then y is Q\n" in rendered and rendered.count("^") >= 2


def test_a_syntax_error_and_bad_utf8_in_a_library_show_its_line(project):
    (project / "levels.fz").write_bytes(b"terms lv = uniform S M L\nterms t = uniform A \xff B\n")
    err = refused(write_main(project, "levels.fz"))
    d = err.first
    assert d.code == "bad-encoding" and (d.span.line, d.span.col) == (2, 21)
    assert "    terms t = uniform A \ufffd B\n" + " " * 24 + "^" in err.render()
    (project / "levels.fz").write_text("terms lv = uniform S M L $\n", encoding="utf-8")
    err = refused(write_main(project, "levels.fz"))
    assert err.first.code == "syntax" and "terms lv = uniform S M L $\n" in err.render()


def test_a_library_with_crlf_bom_and_nfd_names_loads(project):
    text = "\ufeff# levels\r\nterms lv = uniform S M L\r\nterms caf\u0065\u0301 = uniform A B\r\n"
    (project / "levels.fz").write_bytes(text.encode("utf-8"))
    assert [t.name for t in load(write_main(project, "levels.fz")).termsets] == ["lv", "caf\u00e9"]


# --- the command line ----------------------------------------------------------------------


@posix_only
def test_check_refuses_hostile_includes_with_exit_1_and_no_traceback(project, capsys):
    os.mkfifo(project / "fifo.fz")
    for include in ("fifo.fz", "/dev/zero", "../outside/secret.fz", "lv\\u0000.fz", "."):
        main_file = write_main(project, include)
        code, err = finishes(lambda: main(["check", str(main_file)]))
        assert err is None and code == 1, include
        out = capsys.readouterr()
        assert "internal error" not in out.err and "Traceback" not in out.err
        assert SECRET not in out.err + out.out and "^" in out.err


@posix_only
def test_check_refuses_a_device_or_fifo_given_as_the_file(project, capsys):
    os.mkfifo(project / "fifo.fz")
    for path in (str(project / "fifo.fz"), "/dev/zero", str(project)):
        if not os.path.exists(path):
            continue
        code, err = finishes(lambda: main(["check", path]))
        assert err is None and code == 1, path
        assert "internal error" not in capsys.readouterr().err
    assert stat.S_ISFIFO(os.stat(project / "fifo.fz").st_mode)


def test_a_top_level_path_no_file_can_have_is_a_dsl_error(project):
    for path in ("a\0b.fz", str(project / "\udc80.fz"), str(project)):
        _, err = finishes(lambda: digfuzz.load(path))
        assert isinstance(err, DslError), (path, err)
        assert err.first.code in ("missing-file", "not-a-file")

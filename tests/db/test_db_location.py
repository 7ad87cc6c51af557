"""Where a database is and where its runs' artifacts go (lunarexp.db.location): two
databases never share a run folder, however their URLs are written."""

from __future__ import annotations

from pathlib import Path

from lunarexp.db.location import artifact_root, database_key, display_url, results_folder


def test_two_databases_of_one_name_under_one_results_dir_get_two_run_folders(tmp_path):
    # The case: results/lunarexp.db and new/lunarexp.db, one results_dir.
    first = artifact_root(tmp_path / "results", f"sqlite:///{tmp_path}/results/lunarexp.db")
    second = artifact_root(tmp_path / "results", f"sqlite:///{tmp_path}/new/lunarexp.db")
    assert first != second
    assert first.parent == second.parent == tmp_path / "results" / "runs"
    assert first.name.startswith("lunarexp-") and second.name.startswith("lunarexp-")


def test_a_database_keeps_its_folder_whether_its_path_is_relative_or_absolute(
    tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    assert (
        database_key("sqlite:///results/lunarexp.db")
        == database_key(f"sqlite:///{tmp_path}/results/lunarexp.db")
        == database_key(f"sqlite:///{tmp_path}/results/../results/lunarexp.db")
    )


def test_a_server_database_keys_on_host_and_name_not_on_user_driver_or_password():
    key = database_key("postgresql+psycopg://alice:secret@dbhost:5432/lunarexp")
    assert key == database_key("postgresql://bob@dbhost:5432/lunarexp")
    assert key.startswith("lunarexp-") and "secret" not in key
    assert key != database_key("postgresql://alice@otherhost:5432/lunarexp")
    assert key != database_key("postgresql://alice@dbhost:5432/lunarexp2")


def test_display_url_masks_a_password_even_in_an_unparsable_url():
    assert display_url("postgresql+psycopg://u:secret@h/db") == "postgresql+psycopg://u:***@h/db"
    assert "secret" not in display_url("postgresql://u:secret@h:notaport/db")
    assert display_url("sqlite:///results/lunarexp.db") == "sqlite:///results/lunarexp.db"


def test_the_results_folder_of_a_sqlite_database_is_its_folder_and_a_server_has_none():
    assert results_folder("sqlite:////data/exp/a.db") == Path("/data/exp")
    assert results_folder("sqlite:///a.db") == Path(".")
    assert results_folder("postgresql://u@h/db") is None
    assert results_folder("sqlite://") is None  # in memory

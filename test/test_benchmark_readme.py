"""The README's benchmark section is rendered from measured figures, not typed."""

from __future__ import annotations

from pathlib import Path

from ums_control.benchmark import BEGIN, END, readme_table, update_readme


def test_readme_section_is_replaced_with_the_measured_figures(tmp_path: Path) -> None:
    results = {
        "machine": {"cores": 2, "cpu": "CPU", "python": "3.11", "numpy": "2", "platform": "p"},
        "offline": {"fjm_30s_1kHz_fjm_pbsmo_pbhsmc_s": 0.917},
        "ros": {"composed_sim_s_per_wall_s": 1.61},
    }
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{BEGIN}\nold | 9.99\n{END}\noutro\n", encoding="utf-8")
    update_readme(readme, readme_table(results))
    text = readme.read_text(encoding="utf-8")
    assert text.startswith("intro\n") and text.endswith("\noutro\n")
    assert "9.99" not in text
    assert "| 30 s FJM run at 1 kHz, one core, best of 5 | 0.917 | s |" in text
    assert "| 1.61 | × | ≥ 5 |" in text
    assert "Monte Carlo" not in text  # figures that were not measured are left out

"""The host description an evaluation report carries: CPU model from /proc/cpuinfo, package versions, header line."""

from quadwarp.eval.host import cpu_model, host_info, host_text, package_versions


def test_cpu_model_reads_the_model_name(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 9454 48-Core Processor\n")
    assert cpu_model(info) == "AMD EPYC 9454 48-Core Processor"
    assert isinstance(cpu_model(tmp_path / "missing"), str)  # falls back to the platform's name


def test_package_versions_and_host_text():
    import torch
    import warp as wp

    assert package_versions(("warp-lang", "no-such-dist-qw")) == {"warp-lang": wp.config.version,
                                                                  "no-such-dist-qw": None}
    host = host_info("cpu")
    assert host["card"] is None and host["torch_threads"] == torch.get_num_threads()
    assert host["cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    line = host_text(host)
    assert line.startswith(f"host {host['cpu']} ({host['cpu_capability']}, ") and f"torch {torch.__version__}" in line
    assert host_text(None) == "host unknown"

#!/usr/bin/env python3
"""Packs the built tdm package (build/python/tdm) into a wheel, with the standard library only
(Debian has no `wheel` builder in the base system):

    make_wheel.py PACKAGE_DIR VERSION OUT_DIR     -> OUT_DIR/tdm-VERSION-<py>-<py>-<platform>.whl

The extension is built for this interpreter and platform, so the tags are this interpreter's
(cp311-cp311-linux_x86_64 on Debian 12). numpy is the one requirement; pip takes it from the
system (a venv made with --system-site-packages) or from the venv. The layout is the wheel
format's (PEP 427): the package, then tdm-VERSION.dist-info with METADATA, WHEEL and a RECORD
of every file's sha256 and size.
"""
import base64
import hashlib
import os
import sys
import sysconfig
import zipfile


def digest(data):
    return "sha256=" + base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()


def main():
    if len(sys.argv) != 4:
        sys.exit("usage: make_wheel.py PACKAGE_DIR VERSION OUT_DIR")
    package, version, out_dir = sys.argv[1:]
    python_tag = f"cp{sys.version_info.major}{sys.version_info.minor}"
    platform_tag = sysconfig.get_platform().replace("-", "_").replace(".", "_")
    name = f"tdm-{version}-{python_tag}-{python_tag}-{platform_tag}.whl"
    info = f"tdm-{version}.dist-info"
    files = []
    for root, dirs, names in os.walk(package):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for n in sorted(names):
            if n.endswith(".pyc"):
                continue
            path = os.path.join(root, n)
            files.append((os.path.join("tdm", os.path.relpath(path, package)), open(path, "rb").read()))
    if not any(f.startswith("tdm/_tdm") for f, _ in files):
        sys.exit(f"make_wheel.py: no _tdm extension in {package} (build it first)")
    metadata = (f"Metadata-Version: 2.1\nName: tdm\nVersion: {version}\n"
                "Summary: Temporal Difference Models: the signed LCM bus, tasks and trained runs from Python\n"
                "Requires-Python: >=3.9\nRequires-Dist: numpy\n").encode()
    wheel = (f"Wheel-Version: 1.0\nGenerator: tdm make_wheel.py\nRoot-Is-Purelib: false\n"
             f"Tag: {python_tag}-{python_tag}-{platform_tag}\n").encode()
    files += [(f"{info}/METADATA", metadata), (f"{info}/WHEEL", wheel), (f"{info}/top_level.txt", b"tdm\n")]
    record = "".join(f"{path},{digest(data)},{len(data)}\n" for path, data in files) + f"{info}/RECORD,,\n"
    os.makedirs(out_dir, exist_ok=True)
    target = os.path.join(out_dir, name)
    tmp = target + ".tmp"
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for path, data in files:
            z.writestr(path, data)
        z.writestr(f"{info}/RECORD", record)
    os.replace(tmp, target)
    print(target)


if __name__ == "__main__":
    main()

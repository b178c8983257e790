"""``wingtunnel security create-keystore DIR`` / ``create-enclave DIR ENCLAVE``: SROS2-layout keystores.

The enclaves are the session's (``/wingtunnel/plant_sim``, ``controller``, ``stopper``, ``recorder``,
``live``, ``operator``; ``all`` makes every one), each with the permissions of
:mod:`wingtunnel.security.policy`. See docs/security.md.
"""

from __future__ import annotations

import argparse

MAX_VALID_DAYS = 36_500  # 100 years (a certificate's dates must stay representable)

HELP = ("DDS Security keystores (SROS2 layout): create-keystore DIR, create-enclave DIR ENCLAVE|all, "
        "check DIR, policy [FILE]")


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    ks = sub.add_parser("create-keystore", help="a new keystore: CA, governance")
    ks.add_argument("dir", help="new or empty directory")
    en = sub.add_parser("create-enclave", help="key, certificate and permissions of one enclave")
    en.add_argument("dir", help="the keystore")
    en.add_argument("enclave",
                    help="/wingtunnel/<plant_sim|controller|stopper|recorder|live|operator>, or all")
    ck = sub.add_parser("check", help="would the enclaves start? one line naming the file when not")
    ck.add_argument("dir", help="the keystore")
    ck.add_argument("enclave", nargs="?", default="all", help="one enclave, or all (default)")
    po = sub.add_parser("policy", help="the enclaves' permissions as an SROS2 policy file, for ros2 security "
                                       "generate_artifacts -k KEYSTORE -p FILE")
    po.add_argument("file", nargs="?", default="-", help="where to write it (default: standard output)")
    for q in (ks, en):
        q.add_argument("--valid-days", type=float, default=3650.0, metavar="DAYS",
                       help=f"certificate validity, at most {MAX_VALID_DAYS} (default 3650)")


def run(args: argparse.Namespace) -> int:
    from wingtunnel.errors import ConfigError
    from wingtunnel.security import keystore

    if args.action == "policy":
        import sys
        from pathlib import Path

        from wingtunnel.security.policy import sros2_policy_xml

        text = sros2_policy_xml()
        if args.file == "-":
            sys.stdout.buffer.write(text)
            return 0
        try:
            Path(args.file).write_bytes(text)
        except OSError as exc:
            raise ConfigError(f"policy: cannot write {args.file}: {exc.strerror}") from None
        print(f"policy {args.file}: {len(keystore.all_enclaves())} enclaves; next: ros2 security "
              f"generate_artifacts -k KEYSTORE -p {args.file}")
        return 0
    if args.action == "check":
        from wingtunnel.security.check import check_enclave

        for name in keystore.all_enclaves() if args.enclave == "all" else [args.enclave]:
            print(f"enclave {name}: ok ({check_enclave(args.dir, name)})")
        return 0
    from wingtunnel.cli._options import number

    number("--valid-days", args.valid_days, gt=0, le=MAX_VALID_DAYS)
    if args.action == "create-keystore":
        from wingtunnel.cli._options import output_dir

        output_dir(args.dir, "create-keystore")
        path = keystore.create_keystore(args.dir, valid_days=args.valid_days)
        print(f"keystore {path}: CA and governance created; next: wingtunnel security create-enclave "
              f"{path} all")
        return 0
    names = keystore.all_enclaves() if args.enclave == "all" else [args.enclave]
    for name in names:
        d = keystore.create_enclave(args.dir, name, valid_days=args.valid_days)
        print(f"enclave {name}: {d}")
    return 0

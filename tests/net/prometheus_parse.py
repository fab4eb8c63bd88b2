"""Reads a Prometheus text exposition with the official Python client's parser
(Debian package python3-prometheus-client) and prints it as JSON:
[{"name", "type", "samples": [[name, labels, value], ...]}, ...].
Exit code 1, with the parser's error, when the text does not parse.
Used by tests/net/http_endpoints_test.cc.

    /usr/bin/python3 tests/net/prometheus_parse.py METRICS.txt
"""
import json
import math
import sys

from prometheus_client.parser import text_string_to_metric_families


def main():
    text = open(sys.argv[1], encoding="utf-8").read()
    try:
        fams = [{"name": f.name, "type": f.type,
                 "samples": [[s.name, s.labels, s.value if math.isfinite(s.value) else str(s.value)]
                             for s in f.samples]}
                for f in text_string_to_metric_families(text)]
    except Exception as e:  # the parser raises ValueError (and others) on bad text
        print("parse error: %s" % e, file=sys.stderr)
        return 1
    json.dump(fams, sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())

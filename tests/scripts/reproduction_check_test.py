#!/usr/bin/env python3
"""scripts/reproduction_check.py on a pipeline's outputs written by hand: a fingerprint compared
with itself reproduces; one last-bit change, or one changed figure of one sequence, is found in
its stage and named, and the stages before it stay identical."""
import io
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest
from contextlib import redirect_stdout

sys.path.insert(0, os.path.dirname(sys.argv[1]))
import reproduction_check as rc  # noqa: E402


def write_runs(root, model_loss_at_20=0.5, sequence_speed=1.25):
    os.makedirs(f"{root}/evaluator")
    os.makedirs(f"{root}/model")
    os.makedirs(f"{root}/evaluation")
    sequences = [{"id": "a", "frames": 60, "max_joint_speed_mps": 2.0, "split": "train"},
                 {"id": "b", "frames": 90, "max_joint_speed_mps": sequence_speed, "split": "test"}]
    with open(f"{root}/data_stats.json", "w") as f:
        json.dump({"root": "x", "sequences": sequences}, f)
    with open(f"{root}/evaluator/train_log.jsonl", "w") as f:
        f.write('{"loss": 3.0, "step": 10}\n{"loss": 2.0, "step": 20}\n')
    with open(f"{root}/model/train_log.jsonl", "w") as f:
        f.write('{"contrastive": 1.5, "text_step": 50}\n')  # text pretraining: not a step's loss
        f.write(json.dumps({"total": 0.75, "step": 10}) + "\n")
        f.write(json.dumps({"total": model_loss_at_20, "step": 20}) + "\n")
    results = {"results": {"Model": {"full": {"fid": {"mean": 1.5, "ci95": 0.1}, "note": "x"}}}}
    with open(f"{root}/evaluation/results.json", "w") as f:
        json.dump(results, f)


def compare_output(here, reference):
    out = io.StringIO()
    with redirect_stdout(out):
        rc.compare(here, reference)
    return out.getvalue()


class ReproductionCheck(unittest.TestCase):
    def fingerprint(self, tmp, name, **changes):
        write_runs(f"{tmp}/{name}", **changes)
        rc.fingerprint(f"{tmp}/{name}", f"{tmp}/{name}.json")
        return f"{tmp}/{name}.json"

    def test_fingerprint_holds_each_stage(self):
        with tempfile.TemporaryDirectory() as tmp:
            with open(self.fingerprint(tmp, "a")) as f:
                stages = json.load(f)["stages"]
        self.assertEqual(stages["dataset (data stats)"]["frames, sum over 2 sequences"], 150)
        self.assertEqual(stages["dataset (data stats)"]["max_joint_speed_mps, sum over 2 sequences"], 3.25)
        self.assertEqual(stages["evaluator training (losses)"], {"step 10": 3.0, "step 20": 2.0})
        self.assertEqual(stages["model training (losses)"], {"step 10": 0.75, "step 20": 0.5})
        self.assertEqual(stages["evaluation (metric means)"], {"Model / full / fid": 1.5})

    def test_same_numbers_reproduce(self):
        with tempfile.TemporaryDirectory() as tmp:
            a, b = self.fingerprint(tmp, "a"), self.fingerprint(tmp, "b")
            rc.record(b, f"{tmp}/reference.json", "machine B", "abc1234")
            out = compare_output(a, f"{tmp}/reference.json")
        self.assertIn("machine B", out)
        self.assertEqual(out.count("identical"), 4, out)
        self.assertTrue(out.rstrip().endswith("reproduced bit for bit"), out)

    def test_a_last_bit_of_one_loss_is_found(self):
        with tempfile.TemporaryDirectory() as tmp:
            a = self.fingerprint(tmp, "a")
            b = self.fingerprint(tmp, "b", model_loss_at_20=math.nextafter(0.5, 1.0))
            out = compare_output(b, a)
        self.assertIn("dataset (data stats): identical", out)
        self.assertIn("evaluator training (losses): identical", out)
        self.assertIn("model training (losses): DIFFERS, 1 of 2 numbers", out)
        self.assertIn("at step 20", out)
        self.assertTrue(out.rstrip().endswith("not reproduced bit for bit"), out)

    def test_one_figure_of_one_sequence_changes_the_digest(self):
        with tempfile.TemporaryDirectory() as tmp:
            a = self.fingerprint(tmp, "a")
            b = self.fingerprint(tmp, "b", sequence_speed=math.nextafter(1.25, 2.0))
            out = compare_output(b, a)
        self.assertIn("dataset (data stats): DIFFERS", out)
        self.assertIn("digest of every figure differs", out)

    def test_the_script_runs_from_the_command_line(self):
        with tempfile.TemporaryDirectory() as tmp:
            a = self.fingerprint(tmp, "a")
            done = subprocess.run([sys.executable, sys.argv[1], "compare", a, a], capture_output=True, text=True)
            usage = subprocess.run([sys.executable, sys.argv[1], "nonsense"], capture_output=True, text=True)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertIn("reproduced bit for bit", done.stdout)
        self.assertNotEqual(usage.returncode, 0)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])

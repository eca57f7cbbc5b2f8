"""The gain U-Net (paper V-C): architecture, data, training, checkpoints, weights, shipped model."""

from __future__ import annotations

import argparse
import warnings

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

import gain_model
from gain_model import GainModel, exact_gain
from gain_model import model as model_mod
from gain_model.data import GainDataset, generate, greedy_exploration, save
from gain_model.evaluate import HELD_OUT_FAMILY, evaluate, frontier_heuristic, spearman
from gain_model.features import input_stack, ray_counts, ray_gain, shadow_boundary
from gain_model.model import WeightsError, load_network, save_weights
from gain_model.train import TrainingInputError, masked_bce, parser, train
from gain_model.unet import GainUNet, add_inputs, count_layers, widen
from synth.model.generators import caves_map, rooms_map

SMALL = (4, 4, 8, 8, 8, 8, 8)


def test_unet_layer_counts():
    net = GainUNet()
    counts = count_layers(net)
    assert counts["conv3x3"] == 19
    assert counts["stride2"] == 6
    assert counts["batchnorm"] == 19 and counts["leaky_relu"] == 19
    calls = []
    orig = torch.nn.functional.interpolate

    def spy(*a, **k):
        calls.append(k.get("mode"))
        return orig(*a, **k)

    torch.nn.functional.interpolate = spy
    try:
        net.eval()
        with torch.inference_mode():
            y = net(torch.zeros(1, 3, 64, 64))
    finally:
        torch.nn.functional.interpolate = orig
    assert calls == ["bilinear"] * 6
    assert y.shape == (1, 64, 64)
    with pytest.raises(ValueError, match="multiple of 64"):
        net(torch.zeros(1, 3, 48, 64))


def test_widening_keeps_the_function_and_trains_the_new_channels():
    torch.manual_seed(0)
    net = GainUNet(3, SMALL)
    net.train()
    for _ in range(3):  # batch-norm statistics away from their defaults
        net(torch.rand(4, 3, 64, 64))
    wide = widen(net, (8, 6, 8, 12, 8, 9, 16))
    assert wide.widths == (8, 6, 8, 12, 8, 9, 16)
    x = torch.rand(2, 3, 128, 64)
    for mode in (False, True):  # eval (running statistics) and train (batch statistics)
        net.train(mode), wide.train(mode)
        with torch.no_grad():
            assert torch.allclose(net(x), wide(x), atol=1e-5)
    # the zero weights from new channels into old ones get gradients: the new channels train
    wide.train()
    wide(x).square().mean().backward()
    assert wide.dec[0][0].weight.grad[:4, 6 + 4:].abs().sum() > 0  # old rows, new skip channels
    assert wide.head.weight.grad[:, 4:].abs().sum() > 0
    assert widen(net, SMALL).widths == SMALL
    with pytest.raises(ValueError, match="cannot widen"):
        widen(net, (2, 4, 8, 8, 8, 8, 8))


def test_shadow_boundary_excludes_obstacles():
    free = np.ones((5, 6), dtype=bool)
    free[:, 3] = False  # wall between seen (left) and unseen (right): no frontier
    seen = np.zeros_like(free)
    seen[:, :3] = True
    assert not shadow_boundary(free, seen).any()
    free[2, 3] = True  # a door: frontier on both sides of it
    band = shadow_boundary(free, seen)
    assert band[2, 2] and band[2, 3] and not band[0, 0]
    x = input_stack(free, seen)
    assert x.shape == (3, 5, 6) and x.dtype == np.float32


def _rays_by_walking(free, seen):
    """The ray count by walking each of the eight rays cell by cell (the reference)."""
    h, w = free.shape
    out = np.zeros((h, w), dtype=int)
    for r, c in np.argwhere(free):
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                while (dr or dc) and 0 <= rr < h and 0 <= cc < w and free[rr, cc]:
                    out[r, c] += not seen[rr, cc]
                    rr, cc = rr + dr, cc + dc
    return out


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 11), st.integers(1, 11), st.integers(0, 2**32 - 1))
def test_ray_counts_against_walking_the_rays(h, w, seed):
    rng = np.random.default_rng(seed)
    free = rng.random((h, w)) < 0.75
    seen = rng.random((h, w)) < 0.4
    assert np.array_equal(ray_counts(free, seen), _rays_by_walking(free, seen))


def test_ray_gain_channel():
    free = caves_map(64, seed=3).free
    seen = np.zeros_like(free)
    seen[:, :30] = True
    r = ray_gain(free, seen)
    assert r.max() == 1.0 and not r[~free].any()
    # invariant under the symmetries of the square, like the gain
    for k in range(4):
        turned = ray_gain(np.rot90(free, k).copy(), np.rot90(seen, k).copy())
        assert np.allclose(np.rot90(turned, -k), r)
        assert np.allclose(ray_gain(free[:, ::-1].copy(), seen[:, ::-1].copy())[:, ::-1], r)
    # the rays are part of the field of view: on an open map (no corners to argue about) the
    # ray count never exceeds the exact gain
    open_map = np.ones((9, 9), dtype=bool)
    part = np.zeros_like(open_map)
    part[:4] = True
    assert (ray_counts(open_map, part) <= exact_gain(open_map, part)).all()
    x = input_stack(free, seen, ("free", "seen", "shadow", "rays"))
    assert x.shape == (4, 64, 64) and np.allclose(x[3], r)
    assert not ray_gain(free, free).any()  # nothing left to see


def test_added_input_channels_keep_the_function_and_load_back(tmp_path):
    torch.manual_seed(0)
    net = GainUNet(3, SMALL)
    net.train()
    for _ in range(3):
        net(torch.rand(4, 3, 64, 64))
    grown = add_inputs(net, 4)
    x = torch.rand(2, 4, 64, 64)
    for mode in (False, True):
        net.train(mode), grown.train(mode)
        with torch.no_grad():
            assert torch.allclose(net(x[:, :3]), grown(x), atol=1e-6)
    grown(x).square().mean().backward()
    assert grown.stem[0].weight.grad[:, 3].abs().sum() > 0  # the new channel trains
    with pytest.raises(ValueError, match="cannot drop"):
        add_inputs(grown, 3)
    grown.channels = ("free", "seen", "shadow", "rays")
    save_weights(grown.eval(), tmp_path / "w4.pt")
    model = GainModel.load(tmp_path / "w4.pt", threads=1)
    assert model.channels == ("free", "seen", "shadow", "rays")
    free = caves_map(64, seed=4).free
    seen = np.zeros_like(free)
    seen[:32] = True
    with torch.no_grad():
        want = torch.sigmoid(grown(torch.from_numpy(input_stack(free, seen, grown.channels))[None]))
    assert np.allclose(model.predict(free, seen), want[0].numpy() * free, atol=1e-5)
    blob = torch.load(tmp_path / "w4.pt", weights_only=True)
    for bad in (["free", "seen", "shadow", "colour"], ["seen", "free", "shadow", "rays"],
                ["free", "seen", "shadow", "rays", "rays"]):
        blob["channels"] = bad
        torch.save(blob, tmp_path / "bad.pt")
        with pytest.raises(WeightsError, match="input channels"):
            GainModel.load(tmp_path / "bad.pt")


def _tiny_args(tmp_path, data, **kw):
    args = parser().parse_args(
        ["--data", str(data), "--out", str(tmp_path / "run"), "--export", str(tmp_path / "w.pt"),
         "--steps", "12", "--batch", "8", "--threads", "1", "--log-every", "4", "--val-every",
         "4", "--checkpoint-every", "6", "--lr", "3e-3", "--widths", *map(str, SMALL)])
    for k, v in kw.items():
        setattr(args, k, v)
    return args


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "d.npz"
    save(generate(8, 64, seed=123, families=("city", "rooms"), progress=False), path)
    return path


def test_data_labels_are_normalized_exact_gain(tiny_data):
    ds = GainDataset(tiny_data)
    assert len(ds) > 20
    free, seen = ds.masks(3)
    exact = exact_gain(free, seen)
    assert np.allclose(ds.label_of(3), exact / exact.max(), atol=1 / 255)


def test_data_families_and_workers():
    a = generate(6, 32, seed=5, families=("rooms", "clutter", "oblique"), workers=2, progress=False)
    b = generate(6, 32, seed=5, families=("rooms", "clutter", "oblique"), workers=1, progress=False)
    assert all(np.array_equal(a[k], b[k]) for k in a)  # the process count changes nothing
    assert str(a["families"]) == "rooms,clutter,oblique"
    ds_free = np.unpackbits(a["free"], axis=1, count=32 * 32).reshape(-1, 32, 32)
    # map 0 is a rooms crop (one-cell walls), map 1 a clutter crop; different maps, all connected
    assert not np.array_equal(ds_free[0], ds_free[1])
    with pytest.raises(ValueError, match="unknown map family 'forest'"):
        generate(2, 32, seed=0, families=("forest",), progress=False)


def test_data_max_steps_bounds_the_explorations(capsys):
    from gain_model.data import main

    short = generate(3, 32, seed=5, families=("clutter",), window_frac=0.0, max_steps=3,
                     progress=False)
    assert np.bincount(short["map"]).max() <= 3
    long = generate(3, 32, seed=5, families=("clutter",), window_frac=0.0, max_steps=100,
                    progress=False)
    assert len(long["seen"]) > len(short["seen"])
    assert np.array_equal(long["seen"][:3], short["seen"][:3])  # the same exploration, longer
    with pytest.raises(SystemExit) as err:
        main(["--max-steps", "0", "--maps", "1"])
    assert err.value.code == 2 and "--max-steps" in capsys.readouterr().err


def test_data_made_in_pieces_is_one_data_set(tmp_path):
    fams = ("rooms", "clutter")
    paths = [tmp_path / f"{n}.npz" for n in ("whole", "a", "b", "other_size")]
    save(generate(4, 32, seed=5, families=fams, progress=False), paths[0])
    save(generate(2, 32, seed=5, families=fams, progress=False), paths[1])
    save(generate(2, 32, seed=7, families=fams, progress=False), paths[2])  # maps 2, 3 of whole
    whole, parts = GainDataset(paths[0]), GainDataset(paths[1], paths[2])
    for key in ("free", "seen", "label", "map"):
        assert np.array_equal(getattr(whole, key), getattr(parts, key)), key
    save(generate(1, 64, seed=5, families=fams, progress=False), paths[3])
    with pytest.raises(ValueError, match="other_size.npz: maps of size 64"):
        GainDataset(paths[0], paths[3])


def test_data_cli_rejects_an_unknown_family(capsys):
    from gain_model.data import main

    with pytest.raises(SystemExit) as err:
        main(["--families", "caves,forest", "--maps", "1"])
    assert err.value.code == 2
    assert "unknown map family 'forest'" in capsys.readouterr().err


def test_evaluation_reports_steps_rank_correlation_and_groups(tmp_path):
    free = rooms_map(32, seed=9).free
    res = evaluate(GainModel.load(threads=1), [("rooms_32", HELD_OUT_FAMILY, free)], starts=1,
                   max_steps=60, img_dir=tmp_path)
    run = res["maps"][0]["runs"][0]
    assert run["exact_steps"]["0.90"] is not None
    assert run["exact_steps"]["0.90"] <= run["exact_steps"]["0.99"]
    assert -1 <= run["spearman_cnn"] <= 1 and 0 <= run["argmax_quality"] <= 1
    # the hybrid's first proposal is the CNN's argmax, so it never chooses worse
    assert run["argmax_quality"] <= run["hybrid_quality"] <= 1
    assert run["hybrid_steps"]["0.90"] is not None
    assert set(res["groups"]) == {HELD_OUT_FAMILY}
    assert (tmp_path / "gain_eval_rooms_32.png").stat().st_size > 1000
    assert (tmp_path / "gain_eval_residual_decay.png").stat().st_size > 1000
    cov = run["coverage"]
    assert set(cov) == {"exact", "cnn", "hybrid", "frontier"}
    assert all(a <= b for a, b in zip(cov["exact"], cov["exact"][1:], strict=False))
    assert len(cov["exact"]) == run["steps_taken"]["exact"]


def test_proposals_best_first_or_local_maxima():
    from gain_model.model import proposals

    score = np.zeros((6, 9))
    score[1, 1], score[1, 2] = 0.9, 0.8  # one peak and its shoulder
    score[4, 7] = 0.5
    score[4, 4] = 0.95
    allowed = np.ones_like(score, dtype=bool)
    best = [tuple(c) for c in proposals(score, allowed)]
    assert best[:4] == [(4, 4), (1, 1), (1, 2), (4, 7)] and len(best) == score.size
    assert best[4:] == [tuple(c) for c in np.argwhere(score == 0)]  # ties in raster order
    for limit in (1, 3, 4, 6, 54, 99):
        assert [tuple(c) for c in proposals(score, allowed, limit=limit)] == best[:limit]
    peaks = [tuple(c) for c in proposals(score, allowed, spacing=1)]
    assert peaks[:3] == [(4, 4), (1, 1), (4, 7)] and (1, 2) not in peaks  # no shoulder
    allowed[4, 4] = False  # not a candidate: the next cell leads
    assert tuple(proposals(score, allowed, limit=2)[0]) == (1, 1)
    assert len(proposals(score, allowed)) == allowed.sum()


def test_refined_gain_is_exact_at_the_cnn_proposals(monkeypatch):
    model = GainModel.load(threads=1)
    free = caves_map(64, seed=3).free
    seen = np.zeros_like(free)
    seen[:, :30] = True
    exact = exact_gain(free, seen)
    pred = model.predict(free, seen)
    ref = model.refined(free, seen, k=5)
    chosen = ref > 0
    assert 1 <= chosen.sum() <= 5
    assert np.array_equal(ref[chosen], exact[chosen])
    # the CNN's argmax is among the proposals, so the hybrid's choice is at least as good
    assert exact.flat[int(np.argmax(ref))] >= exact.flat[int(np.argmax(pred))]
    # candidates restrict the proposals
    box = np.zeros_like(free)
    box[40:, 40:] = True
    assert not (model.refined(free, seen, box, k=5) * ~box).any()
    # when the best k proposals see nothing new, the exact gain at all candidates is used
    from synth.model.gain import seen_from

    vantage = [tuple(c) for c in np.argwhere(free)[::300][:3]]
    omega = seen_from(free, vantage)
    score = free.astype(float)
    for c in vantage:  # the CNN "prefers" the vantage points, whose gain is zero
        score[c] = 2.0
    monkeypatch.setattr(model, "_forward", lambda f, o: score)
    ref = model.refined(free, omega, k=3)
    assert ref.max() > 0 and all(ref[c] == 0 for c in vantage)
    assert np.array_equal(ref, exact_gain(free, omega))
    everything = np.ones_like(free)  # nothing left to see anywhere: zeros, quickly
    assert not model.refined(free, everything, k=3).any()
    with pytest.raises(ValueError, match="k must be"):
        model.refined(free, seen, k=0)
    assert model.refined(free, omega, k=3, spacing=2).max() > 0
    assert np.array_equal(GainModel(None).refined(free, seen), exact)


def test_greedy_exploration_increases_coverage():
    free = rooms_map(32, seed=1).free
    ex = greedy_exploration(free, tuple(np.argwhere(free)[0]))
    assert all(b > a for a, b in zip(ex.coverage, ex.coverage[1:], strict=False))
    assert ex.coverage[-1] >= 0.99


def test_short_training_lowers_the_loss_and_resume_is_exact(tiny_data, tmp_path):
    card = train(_tiny_args(tmp_path / "a", tiny_data))
    hist = card["history"]
    assert hist[-1]["val"] < hist[0]["val"]
    assert (tmp_path / "a" / "run" / "loss_curve.png").exists()
    net = load_network(tmp_path / "a" / "w.pt")
    # interrupted after 6 steps (the checkpoint), then resumed: the same weights as straight
    b = _tiny_args(tmp_path / "b", tiny_data, steps=12)
    argsb = argparse.Namespace(**vars(b))
    argsb.steps = 12
    # run to the first checkpoint by a run whose loop we cut with a fake KeyboardInterrupt
    calls = {"n": 0}
    orig_step = torch.optim.AdamW.step

    def step(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 7:
            raise KeyboardInterrupt
        return orig_step(self, *a, **k)

    torch.optim.AdamW.step = step
    try:
        with pytest.raises(SystemExit, match="checkpoint of step 6"):
            train(argsb)
    finally:
        torch.optim.AdamW.step = orig_step
    argsb.resume = True
    train(argsb)
    net_b = load_network(tmp_path / "b" / "w.pt")
    for (k, va), vb in zip(net.state_dict().items(), net_b.state_dict().values(), strict=True):
        assert torch.equal(va, vb), k
    argsb.steps = 20  # a checkpoint of another schedule is refused, not silently continued
    with pytest.raises(TrainingInputError, match="other --steps"):
        train(argsb)


def test_peak_weighted_loss():
    import torch.nn.functional as F

    logits = torch.tensor([[0.0, 2.0, -1.0]])
    target = torch.tensor([[0.0, 1.0, 0.5]])
    mask = torch.tensor([[1.0, 1.0, 0.0]])  # the third cell is an obstacle
    bce = F.binary_cross_entropy_with_logits(logits, target, reduction="none")[0]
    assert torch.isclose(masked_bce(logits, target, mask), (bce[0] + bce[1]) / 2)
    # a = 3: weights 1 and 1 + 3 * 1 = 4 on the two free cells
    assert torch.isclose(masked_bce(logits, target, mask, 3.0), (bce[0] + 4 * bce[1]) / 5)


def test_fine_tuning_starts_from_the_given_weights(tiny_data, tmp_path):
    base = train(_tiny_args(tmp_path / "a", tiny_data))
    tuned = train(_tiny_args(tmp_path / "b", tiny_data, init=str(tmp_path / "a" / "w.pt"),
                             lr=1e-3))
    # the first validation of the fine-tuning run is already near the base run's final one,
    # far below the base run's first one (a fresh network)
    first_base, last_base = base["history"][0]["val"], base["history"][-1]["val"]
    assert tuned["history"][0]["val"] < (first_base + last_base) / 2
    assert tuned["init"] == str(tmp_path / "a" / "w.pt")
    # wider --widths: the network is widened, and starts where the base run ended
    wider = _tiny_args(tmp_path / "c", tiny_data, init=str(tmp_path / "a" / "w.pt"), lr=1e-3)
    wider.widths = [8, 4, 8, 8, 8, 8, 16]
    widened = train(wider)
    assert widened["widths"] == [8, 4, 8, 8, 8, 8, 16]
    assert widened["history"][0]["val"] < (first_base + last_base) / 2
    narrower = _tiny_args(tmp_path / "c2", tiny_data, init=str(tmp_path / "a" / "w.pt"))
    narrower.widths = [2, 4, 8, 8, 8, 8, 8]
    with pytest.raises(TrainingInputError, match="widths"):
        train(narrower)
    # an added input channel: zero weights from it, so the same start again
    rays = _tiny_args(tmp_path / "e", tiny_data, init=str(tmp_path / "a" / "w.pt"), lr=1e-3,
                      channels=["free", "seen", "shadow", "rays"])
    with_rays = train(rays)
    assert with_rays["channels"] == ["free", "seen", "shadow", "rays"]
    assert with_rays["history"][0]["val"] < (first_base + last_base) / 2
    assert load_network(tmp_path / "e" / "w.pt").channels == ("free", "seen", "shadow", "rays")
    fewer = _tiny_args(tmp_path / "f", tiny_data, init=str(tmp_path / "e" / "w.pt"))
    with pytest.raises(TrainingInputError, match="must extend them"):
        train(fewer)  # 4-channel weights, a 3-channel run
    with pytest.raises(TrainingInputError, match="--channels"):
        train(_tiny_args(tmp_path / "g", tiny_data, channels=["free", "seen", "colour"]))
    (tmp_path / "junk.pt").write_bytes(b"not weights")
    with pytest.raises(TrainingInputError, match="junk.pt"):
        train(_tiny_args(tmp_path / "d", tiny_data, init=str(tmp_path / "junk.pt")))


def test_distillation_from_the_symmetric_teacher(tiny_data, tmp_path):
    from gain_model.features import input_stack
    from gain_model.train import symmetric_teacher

    base = train(_tiny_args(tmp_path / "a", tiny_data))
    net = load_network(tmp_path / "a" / "w.pt")
    # the teacher is the network averaged like GainModel(symmetries=n)
    free = caves_map(64, seed=5).free
    seen = np.zeros_like(free)
    seen[:20] = True
    x = torch.from_numpy(input_stack(free, seen))[None]
    for n in (2, 7, 8):  # 7: a mirrored quarter turn without its partner
        t = symmetric_teacher(net, n)(x)[0].numpy()
        want = GainModel(net, threads=1, symmetries=n).predict(free, seen)
        assert np.allclose(t * free, want, atol=1e-5)
    card = train(_tiny_args(tmp_path / "b", tiny_data, init=str(tmp_path / "a" / "w.pt"),
                            distill=4, lr=1e-3))
    assert card["distill"] == 4 and base["distill"] == 1
    assert card["history"][0]["val"] < base["history"][0]["val"]
    for bad, msg in ((dict(distill=4), "needs --init"), (dict(distill=9), "1..8")):
        with pytest.raises(TrainingInputError, match=msg):
            train(_tiny_args(tmp_path / "c", tiny_data, **bad))


@pytest.mark.parametrize("case", ["missing data", "junk data", "junk init"])
def test_train_cli_bad_input_is_one_line_exit_2(tmp_path, tiny_data, capsys, case):
    from gain_model.train import main

    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not an npz")
    data = {"missing data": tmp_path / "none.npz", "junk data": junk}.get(case, tiny_data)
    argv = ["--data", str(data), "--out", str(tmp_path / "o"), "--export", "", "--steps", "2"]
    if case == "junk init":
        argv += ["--init", str(junk)]
    with pytest.raises(SystemExit) as err:
        main(argv)
    assert err.value.code == 2
    msg = capsys.readouterr().err.strip()
    assert len(msg.splitlines()) == 1 and str(junk if case != "missing data" else data) in msg
    assert not (tmp_path / "o" / "checkpoint.pt").exists()  # nothing written


def test_weights_errors(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"this is not a torch file")
    with pytest.raises(WeightsError, match="corrupt"):
        GainModel.load(bad)
    with pytest.raises(WeightsError, match="not found"):
        GainModel.load(tmp_path / "missing.pt")
    net = GainUNet(3, SMALL)
    save_weights(net, tmp_path / "ok.pt")
    blob = torch.load(tmp_path / "ok.pt", weights_only=True)
    blob["widths"] = [8, 8, 8, 8, 8, 8, 8]
    torch.save(blob, tmp_path / "mismatch.pt")
    with pytest.raises(WeightsError, match="do not match"):
        GainModel.load(tmp_path / "mismatch.pt")
    blob["format"] = "other"
    torch.save(blob, tmp_path / "fmt.pt")
    with pytest.raises(WeightsError, match="not a gain_model weights file"):
        GainModel.load(tmp_path / "fmt.pt")


def test_missing_weights_fall_back_to_exact(monkeypatch, tmp_path):
    monkeypatch.setattr(model_mod, "DEFAULT_WEIGHTS", tmp_path / "none.pt")
    with pytest.warns(RuntimeWarning, match="falling back to the exact gain"):
        m = GainModel.load()
    assert m.backend == "exact"
    free = rooms_map(20, seed=2).free
    seen = np.zeros_like(free)
    seen[:10] = True
    g = exact_gain(free, seen)
    assert np.allclose(m.predict(free, seen), g / g.max())


def test_predict_any_size_and_bad_input(tmp_path):
    save_weights(GainUNet(3, SMALL), tmp_path / "w.pt")
    m = GainModel.load(tmp_path / "w.pt", threads=1)
    free = rooms_map(37, 50, seed=3).free
    seen = np.zeros_like(free)
    out = m.predict(free, seen)
    assert out.shape == (37, 50) and out.dtype == np.float64
    assert np.all(out[~free] == 0) and np.all((out >= 0) & (out <= 1))
    cells = [tuple(c) for c in np.argwhere(free)[:5]]
    part = m.predict(free, seen, cells)
    assert np.count_nonzero(part) <= 5 and np.allclose(part[tuple(np.array(cells).T)],
                                                       out[tuple(np.array(cells).T)])
    with pytest.raises(TypeError, match="boolean"):
        m.predict(free.astype(np.uint8), seen)
    with pytest.raises(ValueError, match="NaN"):
        m.predict(np.full(free.shape, np.nan), seen)
    with pytest.raises(ValueError, match="shape"):
        m.predict(free, seen[:, :10])


def test_shipped_weights_beat_the_frontier_heuristic():
    assert model_mod.DEFAULT_WEIGHTS.exists(), "the shipped weights are part of the project"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = GainModel.load(threads=2)
    assert m.backend == "cnn"
    rho_cnn, rho_h = [], []
    for seed in (5001, 5002, 5003):  # caves: a family never used in training
        free = caves_map(64, seed=seed).free
        ex = greedy_exploration(free, tuple(np.argwhere(free)[len(np.argwhere(free)) // 2]),
                                max_steps=4)
        for seen, gain in zip(ex.seen, ex.gain, strict=True):
            rho_cnn.append(spearman(m.predict(free, seen)[free], gain[free]))
            rho_h.append(spearman(frontier_heuristic(free, seen)[free], gain[free]))
    assert np.nanmean(rho_cnn) > np.nanmean(rho_h)


def test_package_exports():
    assert gain_model.exact_gain is exact_gain
    assert gain_model.GainModel is GainModel


def test_fused_inference_network_matches_the_trained_one():
    from gain_model.model import fuse_batchnorm

    net = GainUNet(3, SMALL)
    torch.manual_seed(0)
    net.train()
    with torch.no_grad():  # give the batch norms non-trivial running statistics
        for _ in range(3):
            net(torch.rand(4, 3, 64, 64))
    net.eval()
    x = torch.rand(2, 3, 64, 128)
    with torch.inference_mode():
        assert torch.allclose(net(x), fuse_batchnorm(net)(x), atol=1e-4)
    # GainModel runs the fused network in the NHWC layout: the same prediction
    free = caves_map(64, 128, seed=6).free
    seen = np.zeros_like(free)
    seen[:, :40] = True
    with torch.inference_mode():
        want = torch.sigmoid(net(torch.from_numpy(input_stack(free, seen))[None]))[0].numpy()
    assert np.allclose(GainModel(net, threads=1).predict(free, seen), want * free, atol=1e-5)


def test_averaging_over_the_symmetries_makes_the_prediction_invariant():
    free = caves_map(64, 48, seed=5).free  # not square: quarter turns change the shape
    seen = np.zeros_like(free)
    seen[:20] = True
    plain = GainModel.load(threads=1)
    sym = GainModel.load(threads=1, symmetries=8)
    p = sym.predict(free, seen)
    assert p.shape == free.shape and not p[~free].any()
    for k in range(4):
        for flip in (False, True):
            f, o = np.rot90(free, k), np.rot90(seen, k)
            if flip:
                f, o = f[:, ::-1], o[:, ::-1]
            q = sym.predict(np.ascontiguousarray(f), np.ascontiguousarray(o))
            q = q[:, ::-1] if flip else q
            assert np.allclose(np.rot90(q, -k), p, atol=1e-5)
    # the plain network is not invariant, and 8 passes average it
    rot = np.rot90(plain.predict(np.rot90(free).copy(), np.rot90(seen).copy()), -1)
    assert not np.allclose(rot, plain.predict(free, seen), atol=1e-3)
    two = GainModel.load(threads=1, symmetries=2).predict(free, seen)
    half = np.rot90(plain.predict(np.rot90(free, 2).copy(), np.rot90(seen, 2).copy()), -2)
    assert np.allclose(two, (plain.predict(free, seen) + half) / 2, atol=1e-6)
    with pytest.raises(ValueError, match="symmetries"):
        GainModel.load(threads=1, symmetries=9)


@pytest.mark.parametrize("argv", [["--k", "0"], ["--spacing", "-1"], ["--symmetries", "9"]])
def test_evaluate_cli_rejects_bad_options(argv, tmp_path, capsys):
    from gain_model.evaluate import main

    with pytest.raises(SystemExit) as err:
        main([*argv, "--out", str(tmp_path / "out")])
    assert err.value.code == 2
    assert argv[0] in capsys.readouterr().err
    assert not (tmp_path / "out").exists()

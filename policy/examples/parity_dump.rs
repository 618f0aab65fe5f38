//! Writes seeded weights and every module's forward on seeded inputs, for the PyTorch parity test
//! (tests/python/test_policy_parity.py):
//!
//!     cargo run -p ringside-policy --release --example parity_dump -- OUT_DIR [paper|small|tiny] [sparse]
//!
//! OUT_DIR gets config.json, vqvae.safetensors, policy.safetensors (the weights, eval mode) and
//! io.safetensors (inputs and Rust outputs).

use std::path::PathBuf;

use ringside_policy::diffusion::Sampler;
use ringside_policy::model::{Stage2Batch, Stage2Model, VqModel};
use ringside_policy::PolicyConfig;
use tch::{Device, Kind, Tensor};

fn perturb(vs: &tch::nn::VarStore) {
    tch::no_grad(|| {
        let mut names: Vec<(String, Tensor)> = vs.variables().into_iter().collect();
        names.sort_by(|a, b| a.0.cmp(&b.0));
        for (name, mut t) in names {
            if name.contains("code_sum") || name.contains("code_count") || name.contains("initialised") {
                continue;
            }
            let n = t.randn_like() * 0.05;
            t += n;
        }
    });
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let out = PathBuf::from(args.get(1).expect("usage: parity_dump OUT_DIR [preset] [sparse]"));
    let mut cfg = PolicyConfig::preset(args.get(2).map_or("small", |s| s.as_str())).unwrap();
    if args.get(3).is_some_and(|s| s == "sparse") {
        cfg = cfg.with_sparse();
    }
    std::fs::create_dir_all(&out).unwrap();
    ringside_policy::set_threads(2);
    tch::manual_seed(1234);
    let dev = Device::Cpu;
    let code = cfg.vq.code_dim as i64;
    let k = cfg.vq.codebook_size as i64;

    let mut vq = VqModel::new(&cfg, dev);
    perturb(&vq.vs);
    tch::no_grad(|| {
        vq.net.quantizer.codebook.copy_(&Tensor::randn([k, code], (Kind::Float, dev)));
    });
    let s2 = Stage2Model::new(&cfg, dev);
    perturb(&s2.vs);

    std::fs::write(out.join("config.json"), cfg.to_json()).unwrap();
    vq.vs.save(out.join("vqvae.safetensors")).unwrap();
    s2.vs.save(out.join("policy.safetensors")).unwrap();

    let mut io: Vec<(String, Tensor)> = Vec::new();
    let mut put = |n: &str, t: &Tensor| io.push((n.to_string(), t.detach().to_kind(Kind::Float).copy().contiguous()));

    tch::no_grad(|| {
        // VQ-VAE.
        let x = Tensor::randn([2, 64, 256], (Kind::Float, dev));
        put("vq.x", &x);
        put("vq.z_e", &vq.net.encode_continuous(&x));
        let idx = vq.net.encode(&x);
        put("vq.indices", &idx.to_kind(Kind::Float));
        let deq = vq.net.quantizer.dequantize(&idx);
        put("vq.dequant", &deq);
        put("vq.decoded", &vq.net.decode(&deq));
        let o = vq.net.forward(&x, false);
        put("vq.recon", &o.recon);
        put("vq.commit", &o.commit);
        // One EMA/reset update from the current codebook (rows = K so no tiling noise).
        // 4 windows of K frames give 4·K/4 = K encoder rows.
        let x2 = Tensor::randn([4, k, 256], (Kind::Float, dev)) * 0.5;
        put("vq.ema_x", &x2);
        put("vq.ema_codebook_before", &vq.net.quantizer.codebook);
        // Mark as initialised with count 1 and sum = codebook (the state after initialisation).
        let cb = vq.net.quantizer.codebook.copy();
        for (n, mut t) in vq.vs.variables() {
            if n.ends_with("code_sum") {
                t.copy_(&cb);
            } else if n.ends_with("code_count") || n.ends_with("initialised") {
                let _ = t.fill_(1.0);
            }
        }
        let z = vq.net.encoder.forward(&x2.permute([0, 2, 1]));
        let q = vq.net.quantizer.forward(&z, true);
        put("vq.ema_indices", &q.indices.to_kind(Kind::Float));
        put("vq.ema_zq", &q.z_q);
        put("vq.ema_codebook_after", &vq.net.quantizer.codebook);
    });

    tch::no_grad(|| {
        let l = cfg.stage2.block_size as i64;
        let b = 3;
        let lat = Tensor::randn([b, l, code], (Kind::Float, dev));
        let oppo = Tensor::randn([b, l, 252], (Kind::Float, dev));
        let ctrl = cfg.stage2.ctrl_dim.map(|c| Tensor::randn([b, l, c as i64], (Kind::Float, dev)));
        put("s2.latents", &lat);
        put("s2.oppo", &oppo);
        if let Some(c) = &ctrl {
            put("s2.ctrl", c);
        }
        let p = s2.network.condition(&lat, &oppo, ctrl.as_ref(), None, None, false);
        put("s2.cond", &p);
        let valid = Tensor::ones([b, l], (Kind::Float, dev));
        let _ = valid.narrow(1, l - 3, 3).get(1).fill_(0.0);
        put("s2.valid", &valid);
        put("s2.cond_masked", &s2.network.condition(&lat, &oppo, ctrl.as_ref(), None, Some(&valid), false));

        let x_t = Tensor::randn([b, l, code], (Kind::Float, dev));
        let t = Tensor::from_slice(&[37i64, 999, 0]);
        put("s2.x_t", &x_t);
        put("s2.t", &t.to_kind(Kind::Float));
        put("s2.temb", &s2.network.time_embedding(&t));
        let x0 = s2.network.head(&x_t, &t, &p);
        put("s2.x0", &x0);
        let fused = s2.network.fused_head();
        let temb = s2.network.time_embedding(&t).unsqueeze(1);
        put("s2.x0_fused", &fused.apply(&x_t, &fused.offset(&(&p + temb))));
        // One DDIM step at t = 37 → 36 on batch item 0.
        let xt0 = x_t.get(0);
        let x00 = x0.get(0);
        put("s2.ddim_step", &s2.schedule.ddim_step(&xt0, &x00, 37, Some(36)));
        // Whole reference sampling loop on the condition, and the strided one.
        let noise = Tensor::randn([b, l, code], (Kind::Float, dev));
        put("s2.noise", &noise);
        for (name, sampler) in [("ref", Sampler::Reference { steps: 50 }), ("strided", Sampler::Strided { steps: 25 })] {
            let out = s2.schedule.ddim_sample(sampler, &noise, |x, tt| {
                let tv = Tensor::full([b], tt as i64, (Kind::Int64, dev));
                s2.network.head(x, &tv, &p)
            });
            put(&format!("s2.sample_{name}"), &out);
        }

        // Decoder.
        let n = 5;
        let pose = Tensor::randn([n, 4, 256], (Kind::Float, dev));
        let root = Tensor::randn([n, 4, 5], (Kind::Float, dev));
        let dctrl = cfg.stage2.ctrl_dim.map(|c| Tensor::randn([n, 4, c as i64], (Kind::Float, dev)));
        let zp = Tensor::randn([n, code], (Kind::Float, dev));
        let zn = Tensor::randn([n, code], (Kind::Float, dev));
        put("dec.pose", &pose);
        put("dec.root", &root);
        if let Some(c) = &dctrl {
            put("dec.ctrl", c);
        }
        put("dec.z_prev", &zp);
        put("dec.z_new", &zn);
        let (po, ro) = s2.decoder.forward(&pose, &root, dctrl.as_ref(), &zp, &zn, false);
        put("dec.pose_out", &po);
        put("dec.root_out", &ro);

        // Stage-2 losses on a padded batch with fixed t and noise (eval mode, no dropout).
        let lw = l;
        let f = 4 * lw;
        let mask = Tensor::ones([2, lw], (Kind::Float, dev));
        let pmask = Tensor::ones([2, f], (Kind::Float, dev));
        let _ = mask.get(1).narrow(0, lw - 2, 2).fill_(0.0);
        let _ = pmask.get(1).narrow(0, f - 8, 8).fill_(0.0);
        let batch = Stage2Batch {
            latents: Tensor::randn([2, lw, code], (Kind::Float, dev)) * &mask.unsqueeze(-1),
            pose: Tensor::randn([2, f, 256], (Kind::Float, dev)) * &pmask.unsqueeze(-1),
            oppo: Tensor::randn([2, f, 252], (Kind::Float, dev)) * &pmask.unsqueeze(-1),
            root: Tensor::randn([2, f, 5], (Kind::Float, dev)) * &pmask.unsqueeze(-1),
            ctrl: cfg.stage2.ctrl_dim.map(|c| Tensor::randn([2, f, c as i64], (Kind::Float, dev)) * &pmask.unsqueeze(-1)),
            // The paper's network has no ring condition; zeros draw nothing from the generator.
            ring: Tensor::zeros([2, f, ringside_motion::features::RING_DIM as i64], (Kind::Float, dev)),
            mask,
            pose_mask: pmask,
        };
        let lt = Tensor::from_slice(&[5i64, 640]);
        let ln = Tensor::randn([2, lw - 1, code], (Kind::Float, dev));
        let losses = s2.losses(&batch, Some(&lt), Some(&ln), false);
        put("loss.latents", &batch.latents);
        put("loss.pose", &batch.pose);
        put("loss.oppo", &batch.oppo);
        put("loss.root", &batch.root);
        if let Some(c) = &batch.ctrl {
            put("loss.ctrl", c);
        }
        put("loss.mask", &batch.mask);
        put("loss.pose_mask", &batch.pose_mask);
        put("loss.t", &lt.to_kind(Kind::Float));
        put("loss.noise", &ln);
        put("loss.total", &losses.total);
        put("loss.diff", &losses.diff);
        put("loss.pose_loss", &losses.pose);
        put("loss.root_loss", &losses.root);
    });

    let refs: Vec<(&str, &Tensor)> = io.iter().map(|(n, t)| (n.as_str(), t)).collect();
    Tensor::write_safetensors(&refs, out.join("io.safetensors")).unwrap();
    println!("wrote {} tensors to {}", io.len(), out.display());
}

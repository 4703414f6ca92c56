# AGRoL-MLP (protocol.md): AGRoL's blocks without diffusion, sparse input -> motion, Adam.
name: agrol_mlp
method: agrol_mlp
run_dir: runs/agrol_mlp
agrol: {latent_dim: 512, num_blocks: 12}
data: {batch_size: 256}
train:
  optim: {optimizer: adam, lr: 3.0e-4}

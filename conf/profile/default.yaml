# @package _global_
# The default profile: all 5 folds x 5 networks + SDD within about an hour on a 2-core CPU.
# Per network: epochs, training samples drawn per epoch (seeded), validation samples (fixed subset).
profile_name: default
train:
  budget:
    env: {max_epochs: 6, train_samples_per_epoch: 6144, val_samples: 1024}
    inertial: {max_epochs: 6, train_samples_per_epoch: 8192, val_samples: 1024}
    motion: {max_epochs: 4, train_samples_per_epoch: 4096, val_samples: 1024}
    speed: {max_epochs: 5, train_samples_per_epoch: 8192, val_samples: 1024}
    social: {max_epochs: 4, train_samples_per_epoch: 4096, val_samples: 1024}

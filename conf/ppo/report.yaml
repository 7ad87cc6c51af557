# Report's PPO table: [512, 256, 128] ELU actor and critic, gamma 0.99, lambda 0.95,
# lr 1e-3, entropy 0.007, clip 0.2, max grad norm 0.95, 4 mini-batches, 4 epochs.
name: report

// SPDX-License-Identifier: GPL-3.0-or-later
package lfslam.spy;

import java.awt.Component;
import java.awt.Container;
import java.awt.Rectangle;
import java.awt.Window;
import java.awt.event.ActionEvent;
import java.awt.event.MouseEvent;
import java.util.ArrayList;
import java.util.LinkedHashSet;
import java.util.List;
import java.util.Set;
import javax.swing.AbstractAction;
import javax.swing.Action;
import javax.swing.JDesktopPane;
import javax.swing.JTable;
import javax.swing.SwingUtilities;
import javax.swing.Timer;
import lcm.spy.ChannelData;
import lcm.spy.SpyPlugin;

/**
 * lcm-spy plugin for bot_core.image_t (docs/spy.md). lcm-spy finds it on the classpath, opens it
 * on a double-click of an image channel's row, and lists it in the row's right-click menu.
 *
 * <p>-Dlfslam.spy.open=CH1,CH2 (or LFSLAM_SPY_OPEN) double-clicks those channels' rows as soon as
 * they appear, for a screen with no one at it (the test, a wall display).
 */
public class ImagePlugin implements SpyPlugin {
  private static boolean autoOpenStarted;

  public ImagePlugin() {
    startAutoOpen();
  }

  @Override
  public boolean canHandle(long fingerprint) {
    try {
      return fingerprint == bot_core.image_t.LCM_FINGERPRINT;
    } catch (LinkageError e) {  // the generated types are not on the classpath
      return false;
    }
  }

  @Override
  public Action getAction(JDesktopPane jdp, ChannelData cd) {
    // lcm-spy also calls this with (null, null), only to read the action's name.
    return new AbstractAction("Image (lfslam)") {
      @Override
      public void actionPerformed(ActionEvent e) {
        if (cd != null) ImageViewer.open(jdp, cd);
      }
    };
  }

  private static synchronized void startAutoOpen() {
    if (autoOpenStarted) return;
    autoOpenStarted = true;
    String spec = System.getProperty("lfslam.spy.open", System.getenv("LFSLAM_SPY_OPEN"));
    if (spec == null || spec.isBlank()) return;
    Set<String> pending = new LinkedHashSet<>();
    for (String c : spec.split(",")) {
      if (!c.isBlank()) pending.add(c.trim());
    }
    SwingUtilities.invokeLater(() -> {
      Timer t = new Timer(200, null);
      t.addActionListener(e -> {
        for (Window w : Window.getWindows()) {
          List<JTable> tables = new ArrayList<>();
          findTables(w, tables);
          for (JTable table : tables) openRows(table, pending);
        }
        if (pending.isEmpty()) t.stop();
      });
      t.start();
    });
  }

  private static void findTables(Component c, List<JTable> out) {
    if (c instanceof JTable) out.add((JTable) c);
    if (c instanceof Container) {
      for (Component k : ((Container) c).getComponents()) findTables(k, out);
    }
  }

  /** A double-click on the row of each pending channel, through lcm-spy's own mouse handling. */
  private static void openRows(JTable table, Set<String> pending) {
    if (table.getColumnCount() == 0 || !"Channel".equals(table.getColumnName(0))) return;
    for (int r = 0; r < table.getRowCount(); ++r) {
      Object name = table.getValueAt(r, 0);
      String type = table.getColumnCount() > 1 ? String.valueOf(table.getValueAt(r, 1)) : "";
      if (name == null || !pending.contains(name.toString()) || !type.contains("image_t")) continue;
      pending.remove(name.toString());
      Rectangle cell = table.getCellRect(r, 0, true);
      long now = System.currentTimeMillis();
      table.dispatchEvent(new MouseEvent(table, MouseEvent.MOUSE_CLICKED, now, 0,
          cell.x + cell.width / 2, cell.y + cell.height / 2, 2, false, MouseEvent.BUTTON1));
    }
  }
}
